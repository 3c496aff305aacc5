// render_benchmark [--scenario FILE] [--frames N] [--threads N] [--warmup N]
//                  [--output FILE.md|FILE.json]
//
// Times Simulator::renderFrame() (colour + depth + all noise at the scenario's
// resolution) along the scenario's scripted drive (default: office_loop in
// small_office) and prints the median and 90th percentile ms per frame and the
// frame rate. With --output (repeatable) it also writes the numbers as
// Markdown or JSON (by extension), atomically.
#include <omp.h>
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "groundfusion_core/io/command_line.h"
#include "groundfusion_sim/dataset_writer.h"
#include "groundfusion_sim/renderer.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/simulator.h"

namespace {

std::string cpuModel() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t c = line.find(':');
      if (c != std::string::npos) return line.substr(c + 2);
    }
  }
  return "unknown";
}

double processCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double loadAverage() {
  std::ifstream f("/proc/loadavg");
  double l = -1.0;
  f >> l;
  return l;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return 0.0;
  const double pos = p * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

constexpr char kUsage[] =
    "usage: render_benchmark [--scenario FILE] [--frames N] [--threads N] "
    "[--warmup N] [--output FILE.md|.json]\n";

int run(int argc, char** argv) {
  using namespace groundfusion::sim;
  std::string scenario_path = defaultConfigDir() + "/scenarios/office_loop.yaml";
  std::vector<std::string> outputs;
  int frames = 300, threads = 2, warmup = 10;
  groundfusion::CommandLine cli("render_benchmark", kUsage);
  cli.string("--scenario", &scenario_path)
      .integer("--frames", &frames, 1, INT_MAX)
      .integer("--threads", &threads, 1, INT_MAX)
      .integer("--warmup", &warmup, 0, INT_MAX)
      .strings("--output", &outputs);
  cli.parse(argc, argv);
  Scenario sc = loadScenario(scenario_path);
  sc.drops = DropConfig();  // time every frame
  omp_set_num_threads(threads);
  Simulator sim(sc);
  const double frame_dt = 1.0 / sc.camera.rate_hz;
  std::vector<double> ms, cpu, setup, raster, shade, blur, sensor, depth;
  const double load_before = loadAverage();
  long valid_pixels = 0;
  for (int k = 0; k < warmup + frames; ++k) {
    const auto cmd = sim.scriptedCommand();
    sim.setVelocityCommand(cmd.first, cmd.second);
    sim.step(frame_dt);
    const double c0 = processCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    const RenderedFrame f = sim.renderFrame();
    const double dt = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const double dc = processCpuMs() - c0;
    if (k >= warmup) {
      ms.push_back(dt);
      cpu.push_back(dc);
      const auto& tm = sim.renderer().lastTiming();
      setup.push_back(tm.setup_ms);
      raster.push_back(tm.raster_ms);
      shade.push_back(tm.shade_ms);
      blur.push_back(tm.blur_ms);
      sensor.push_back(tm.colour_sensor_ms);
      depth.push_back(tm.depth_ms);
      valid_pixels += cv::countNonZero(f.depth_m);
    }
  }
  const double median = percentile(ms, 0.5), p90 = percentile(ms, 0.9);
  const double cpu_median = percentile(cpu, 0.5);
  const double load_after = loadAverage();
  const char* wait_env = std::getenv("OMP_WAIT_POLICY");
  const std::string wait_policy = wait_env ? wait_env : "unset";
  double mean = 0.0;
  for (double v : ms) mean += v;
  mean /= ms.size();
  const auto cam = sim.camera();
  std::printf("render_benchmark: %s (%s), %dx%d, %d threads, %d frames\n", sc.name.c_str(),
              sc.world.name.c_str(), cam.width, cam.height, threads, frames);
  std::printf("  median %.2f ms, p90 %.2f ms, mean %.2f ms per frame -> %.1f fps (median), valid depth %.1f %%\n",
              median, p90, mean, 1000.0 / median, 100.0 * valid_pixels / (double(frames) * cam.width * cam.height));
  std::printf("  CPU time (all threads) median %.2f ms per frame; load average %.2f before, %.2f after; OMP_WAIT_POLICY %s\n",
              cpu_median, load_before, load_after, wait_policy.c_str());
  std::printf("  stages (median ms): setup %.2f, rasterise %.2f, shade+colour noise %.2f, motion blur %.2f, "
              "colour sensor %.2f, depth model %.2f\n",
              percentile(setup, 0.5), percentile(raster, 0.5), percentile(shade, 0.5),
              percentile(blur, 0.5), percentile(sensor, 0.5), percentile(depth, 0.5));
  for (const std::string& output : outputs) {
    utsname un;
    uname(&un);
    char date[64];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
    std::ostringstream o;
    const bool json = output.size() > 5 && output.substr(output.size() - 5) == ".json";
    if (json) {
      o << "{\n  \"benchmark\": \"sim_render\",\n  \"scenario\": \"" << sc.name << "\",\n  \"world\": \""
        << sc.world.name << "\",\n  \"width\": " << cam.width << ",\n  \"height\": " << cam.height
        << ",\n  \"threads\": " << threads << ",\n  \"frames\": " << frames
        << ",\n  \"median_ms\": " << median << ",\n  \"p90_ms\": " << p90 << ",\n  \"mean_ms\": " << mean
        << ",\n  \"fps_median\": " << 1000.0 / median << ",\n  \"cpu_ms_median\": " << cpu_median
        << ",\n  \"load_average_before\": " << load_before << ",\n  \"load_average_after\": " << load_after
        << ",\n  \"omp_wait_policy\": \"" << wait_policy << "\"" << ",\n  \"cpu\": \"" << cpuModel()
        << "\",\n  \"hardware_threads\": " << std::thread::hardware_concurrency()
        << ",\n  \"date\": \"" << date << "\"\n}\n";
    } else {
      o << "# Simulator render benchmark\n\n"
        << "Measured by `render_benchmark` (groundfusion_sim): `Simulator::renderFrame()` = rasterise, "
        << "procedural shading, Kinect depth model and colour noise, along the scenario's scripted drive.\n\n"
        << "| scenario | world | resolution | threads | frames | median ms | p90 ms | mean ms | fps (median) | CPU ms/frame |\n"
        << "|---|---|---|---|---|---|---|---|---|---|\n"
        << "| " << sc.name << " | " << sc.world.name << " | " << cam.width << "x" << cam.height << " | "
        << threads << " | " << frames << " | " << std::fixed;
      o.precision(2);
      o << median << " | " << p90 << " | " << mean << " | ";
      o.precision(1);
      o << 1000.0 / median << " | ";
      o.precision(2);
      o << cpu_median << " |\n\n"
        << "CPU: " << cpuModel() << " (" << std::thread::hardware_concurrency()
        << " hardware threads), " << un.sysname << " " << un.release << ", " << date << ".\n"
        << "Load average (1 min) " << load_before << " before, " << load_after
        << " after: the machine is shared, so wall times include waiting for the CPU;\n"
        << "CPU ms/frame is the process CPU time summed over all threads. OMP_WAIT_POLICY: " << wait_policy
        << " (passive: idle threads sleep instead of spinning, which matters when other jobs share the cores).\n"
        << "Target: >= 60 fps on 2 threads.\n";
    }
    writeFileAtomic(output, o.str());
    std::printf("  wrote %s\n", output.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return groundfusion::runTool("render_benchmark", kUsage, [&] { return run(argc, argv); });
}
