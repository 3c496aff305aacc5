#include "oni_writer.h"

#include <cstring>
#include <fstream>
#include <stdexcept>

namespace groundfusion_camera {
namespace testing {

namespace {

// Record types and the codec id of OpenNI2's file format (Source/Core/OniDataRecords.h).
enum : uint32_t {
  kIntProperty = 0x03,
  kGeneralProperty = 0x06,
  kNodeRemoved = 0x07,
  kNodeDataBegin = 0x08,
  kNodeStateReady = 0x09,
  kNewData = 0x0A,
  kEnd = 0x0B,
  kNodeAdded = 0x0D,
  kSeekTable = 0x0E,
};
constexpr uint32_t kMagic = 0x0052494E;         // "NIR\0"
constexpr uint32_t kCodecUncompressed = 0x454E4F4E;  // "NONE"
constexpr size_t kHeaderSize = 28;              // packed RecordHeaderData

class Buffer {
 public:
  template <typename T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void putBytes(const void* data, size_t n) {
    const auto* p = static_cast<const uint8_t*>(data);
    bytes_.insert(bytes_.end(), p, p + n);
  }
  void putString(const std::string& s) {
    put(static_cast<uint32_t>(s.size() + 1));
    putBytes(s.c_str(), s.size() + 1);
  }
  template <typename T>
  void patch(size_t at, const T& v) {
    std::memcpy(bytes_.data() + at, &v, sizeof(T));
  }
  size_t size() const { return bytes_.size(); }
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

// A record: header, fields, payload. Returns where it starts.
size_t record(Buffer* out, uint32_t type, uint32_t node, const Buffer& fields, const void* payload = nullptr,
              size_t payload_size = 0, uint64_t undo = 0) {
  const size_t at = out->size();
  out->put(kMagic);
  out->put(type);
  out->put(node);
  out->put(static_cast<uint32_t>(kHeaderSize + fields.size()));
  out->put(static_cast<uint32_t>(payload_size));
  out->put(undo);
  out->putBytes(fields.bytes().data(), fields.size());
  if (payload_size > 0) out->putBytes(payload, payload_size);
  return at;
}

void generalProperty(Buffer* out, uint32_t node, const std::string& name, const void* data, uint32_t size) {
  Buffer f;
  f.putString(name);
  f.put(size);
  f.putBytes(data, size);
  record(out, kGeneralProperty, node, f);
}

void intProperty(Buffer* out, uint32_t node, const std::string& name, uint64_t value) {
  Buffer f;
  f.putString(name);
  f.put(static_cast<uint32_t>(sizeof(value)));
  f.put(value);
  record(out, kIntProperty, node, f);
}

#pragma pack(push, 1)
struct SeekEntry {
  uint64_t timestamp;
  uint32_t configuration_id;
  uint64_t position;
};
#pragma pack(pop)

}  // namespace

void writeOniFile(const std::string& path, int fps, const std::vector<OniFrame>& frames) {
  if (frames.empty()) throw std::runtime_error("writeOniFile: no frames");
  const int w = frames[0].depth.cols, h = frames[0].depth.rows;
  for (const OniFrame& f : frames) {
    if (f.depth.type() != CV_16UC1 || f.rgb.type() != CV_8UC3 || f.depth.cols != w || f.depth.rows != h ||
        f.rgb.cols != w || f.rgb.rows != h) {
      throw std::runtime_error("writeOniFile: frames of different sizes or types");
    }
  }
  struct Node {
    uint32_t id;
    const char* name;
    uint32_t type;          // 2 depth, 3 image
    uint64_t pixel_format;  // ONI_PIXEL_FORMAT_DEPTH_1_MM = 100, RGB888 = 200
    uint64_t xn_pixel_format;
    int bytes_per_pixel;
    size_t added_at = 0, seek_at = 0, last_data_at = 0;
    std::vector<SeekEntry> index;
  };
  Node nodes[2] = {{1, "Depth", 2, 100, 4, 2, 0, 0, 0, {}}, {2, "Image", 3, 200, 1, 3, 0, 0, 0, {}}};
  const uint64_t first_ts = frames.front().timestamp_us, last_ts = frames.back().timestamp_us;

  Buffer out;
  out.putBytes("NI10", 4);
  out.put(uint8_t{1});
  out.put(uint8_t{0});
  out.put(uint16_t{1});
  out.put(uint32_t{0});
  out.put(last_ts);         // maxTimeStamp
  out.put(uint32_t{2});     // maxNodeId
  for (Node& n : nodes) {
    Buffer f;
    f.putString(n.name);
    f.put(n.type);
    f.put(kCodecUncompressed);
    f.put(static_cast<uint32_t>(frames.size()));
    f.put(first_ts);
    f.put(last_ts);
    f.put(uint64_t{0});  // seek table position, patched below
    n.added_at = record(&out, kNodeAdded, n.id, f);
    intProperty(&out, n.id, "oniRequiredFrameSize", static_cast<uint64_t>(w) * h * n.bytes_per_pixel);
    intProperty(&out, n.id, "xnIsGenerating", 1);
    if (n.type == 2) intProperty(&out, n.id, "xnDeviceMaxDepth", 10000);
    const uint32_t mode[3] = {static_cast<uint32_t>(w), static_cast<uint32_t>(h), static_cast<uint32_t>(fps)};
    generalProperty(&out, n.id, "xnMapOutputMode", mode, sizeof(mode));
    intProperty(&out, n.id, "xnPixelFormat", n.xn_pixel_format);
    intProperty(&out, n.id, "oniPixelFormat", n.pixel_format);
    // XnCropping {XnBool enabled; XnUInt16 x, y, width, height}: disabled.
    uint8_t cropping[12] = {0};
    generalProperty(&out, n.id, "xnCropping", cropping, sizeof(cropping));
    intProperty(&out, n.id, "xnMirror", 0);
  }
  for (const Node& n : nodes) {
    record(&out, kNodeStateReady, n.id, Buffer());
    Buffer f;
    f.put(uint32_t{0xFFFFFFFF});
    f.put(uint64_t{0xFFFFFFFFFFFFFFFF});
    record(&out, kNodeDataBegin, n.id, f);
  }
  uint32_t frame_number = 0;
  for (const OniFrame& frame : frames) {
    ++frame_number;
    for (Node& n : nodes) {
      const cv::Mat image = (n.type == 2 ? frame.depth : frame.rgb);
      const cv::Mat packed = image.isContinuous() ? image : image.clone();
      Buffer f;
      f.put(frame.timestamp_us);
      f.put(frame_number);
      const size_t at = record(&out, kNewData, n.id, f, packed.data, packed.total() * packed.elemSize(),
                               n.last_data_at);
      n.last_data_at = at;
      n.index.push_back({frame.timestamp_us, 0, at});
    }
  }
  for (Node& n : nodes) {
    record(&out, kNodeRemoved, n.id, Buffer(), nullptr, 0, n.added_at);
    std::vector<SeekEntry> table(1, SeekEntry{0, 0, 0});  // frames count from 1
    table.insert(table.end(), n.index.begin(), n.index.end());
    n.seek_at = record(&out, kSeekTable, n.id, Buffer(), table.data(), table.size() * sizeof(SeekEntry));
  }
  record(&out, kEnd, 0, Buffer());
  for (const Node& n : nodes) {
    // The seek table's position: the last field of the node-added record.
    const size_t fields_size = 4 + std::strlen(n.name) + 1 + 4 + 4 + 4 + 8 + 8 + 8;
    out.patch(n.added_at + kHeaderSize + fields_size - 8, static_cast<uint64_t>(n.seek_at));
  }
  std::ofstream file(path, std::ios::binary);
  file.write(reinterpret_cast<const char*>(out.bytes().data()), static_cast<std::streamsize>(out.size()));
  if (!file) throw std::runtime_error("writeOniFile: cannot write " + path);
}

}  // namespace testing
}  // namespace groundfusion_camera
