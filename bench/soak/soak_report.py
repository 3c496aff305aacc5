#!/usr/bin/python3
"""Writes the soak's results page and plot from soak_logger.py's CSV.

usage: soak_report.py SOAK.csv OUT.md OUT.png --frames N --started T --load L
                      --load-after L --code C --cpu NAME

The page: how it was run, a table of the minutes (frames, surfels, resident
memory, processing median / p90, ~path), and the two questions of the soak:
is the memory flat once the map stops growing (the resident memory's change
over the minutes whose surfel count changed by less than 2 %, per 1,000
frames), and does the per-frame cost rise with time (a linear fit of the
per-minute median against frames: the slope per 10,000 frames, and the medians
of the first and the last third).
"""
import argparse
import csv
import os

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('csv')
    ap.add_argument('md')
    ap.add_argument('png')
    for a in ('--frames', '--started', '--load', '--load-after', '--code', '--cpu'):
        ap.add_argument(a, required=True)
    a = ap.parse_args()
    with open(a.csv) as f:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    has_heap = 'heap_in_use_mb' in rows[0]
    if len(rows) < 3:
        raise SystemExit('soak_report: fewer than three minutes in %s' % a.csv)
    col = lambda k: np.array([r[k] for r in rows])
    frames, surfels, rss = col('frames_in'), col('surfels'), col('rss_mb')
    med, p90 = col('processing_median_ms'), col('processing_p90_ms')
    # Minutes after which the map stopped growing: from then on the surfels
    # (and, when logged, the memory the map's arrays and the keyframes hold)
    # within 2 % of the last minute's.
    def settled(v):
        near = np.abs(v - v[-1]) <= 0.02 * abs(v[-1])
        i = len(v) - 1
        while i > 0 and near[i - 1]:
            i -= 1
        return i
    first_stable = settled(surfels)
    if has_heap:
        held = col('map_memory_mb') + col('keyframes_memory_mb')
        first_stable = max(first_stable, settled(held))
        rest = col('heap_in_use_mb') - held  # everything else the process allocated
    rs = rss[first_stable:]
    fr = frames[first_stable:]
    rss_slope = np.polyfit(fr, rs, 1)[0] * 1000.0 if len(rs) >= 2 and fr[-1] > fr[0] else float('nan')
    def slope_of(k):
        v = col(k)[first_stable:]
        good = np.isfinite(v)
        return np.polyfit(fr[good], v[good], 1)[0] * 1000.0 if good.sum() >= 2 and fr[-1] > fr[0] else float('nan')

    ok = np.isfinite(med)
    slope = np.polyfit(frames[ok], med[ok], 1)[0] * 1e4 if ok.sum() >= 2 else float('nan')
    third = max(1, len(rows) // 3)
    first_third, last_third = np.nanmedian(med[:third]), np.nanmedian(med[-third:])

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax1.plot(frames, rss, 'o-', color='tab:blue', label='resident memory')
    if has_heap:
        ax1.plot(frames, col('heap_in_use_mb'), 'v-', color='tab:orange', label='heap in use')
        ax1.plot(frames, col('map_memory_mb') + col('keyframes_memory_mb'), 'd-', color='tab:purple',
                 label='map + keyframes')
        ax1.legend(loc='lower right', fontsize=8)
    ax1.set_ylabel('memory [MB]')
    ax1b = ax1.twinx()
    ax1b.plot(frames, surfels / 1e3, 's--', color='tab:green', label='surfels [thousands]')
    ax1b.set_ylabel('surfels [thousands]')
    ax1.axvline(frames[first_stable], color='grey', lw=0.8, ls=':')
    ax1.set_title('soak: %d frames' % int(frames[-1]))
    ax2.plot(frames, med, 'o-', label='median')
    ax2.plot(frames, p90, '^-', label='p90')
    ax2.set_xlabel('frames in')
    ax2.set_ylabel('processing per frame [ms]')
    ax2.legend(loc='best', fontsize=8)
    fig.tight_layout()
    fig.savefig(a.png + '.tmp.png', dpi=100)
    os.replace(a.png + '.tmp.png', a.png)

    lines = [
        '# Soak: the SLAM nodelet beside the simulator for %s frames' % a.frames, '',
        'Measured by `make soak` (`bench/soak/run_soak.sh`) started %s on %s (2 cores), code %s; load '
        'average %s before, %s after. The simulated TurtleBot2 drives office_loop\'s rectangle 14 times '
        '(`bench/soak/soak_office.yaml`) and the nodelet maps it at idle priority beside the simulator, as in '
        'the demo; `bench/soak/soak_logger.py` samples once a minute (wall clock): the nodelet manager\'s '
        'VmRSS, the processing time of the frames of that minute from `~health`, and the `~path` messages of '
        'that minute (how many, and the largest).' % (a.started, a.cpu, a.code, a.load, a.load_after), '',
        '![resident memory, surfels and per-frame processing time against frames](soak.png)', '',
        '- Memory once the map stopped growing (from then on the surfel count%s within 2 %% of the last '
        'minute\'s: from minute %d, %d frames): %.0f MB then, %.0f MB at the end, a slope of %.2f MB per '
        '1,000 frames.'
        % (' and the memory of the map\'s arrays and keyframes' if has_heap else '', first_stable + 1,
           int(frames[first_stable]), rs[0], rs[-1], rss_slope),
        ] + ([
        '- Of the same minutes, in the nodelet\'s `/diagnostics`: the heap in use (glibc `mallinfo2`: '
        'allocated, including mmapped blocks) went from %.0f to %.0f MB (%.2f MB per 1,000 frames), the map\'s '
        'arrays (allocated capacity) from %.0f to %.0f MB and the keyframes from %.0f to %.0f MB (%d keyframes '
        'at the end); freed but kept by the allocator: %.0f MB at the end.'
        % ((col('heap_in_use_mb')[first_stable], col('heap_in_use_mb')[-1],
            slope_of('heap_in_use_mb'), col('map_memory_mb')[first_stable], col('map_memory_mb')[-1],
            col('keyframes_memory_mb')[first_stable], col('keyframes_memory_mb')[-1], int(col('keyframes')[-1]),
            col('heap_free_held_mb')[-1])),
        '- Everything else the process allocated (heap in use minus the map\'s arrays and keyframes): %.0f MB '
        'at minute 3, %.0f MB at the end; over the minutes above, %.2f MB per 1,000 frames.'
        % (rest[min(2, len(rest) - 1)], rest[-1],
           np.polyfit(fr, rest[first_stable:], 1)[0] * 1000.0 if len(fr) >= 2 and fr[-1] > fr[0] else float('nan'))
        ] if has_heap else []) + [
        '- Per-frame processing time: median %.1f ms over the first third of the minutes, %.1f ms over the '
        'last; a linear fit of the per-minute median against frames rises %.2f ms per 10,000 frames.'
        % (first_third, last_third, slope),
        '- `~path`: at most %d poses (%.0f kB) a message, %d messages in the last minute.'
        % (int(col('path_poses_max').max()), col('path_bytes_max').max() / 1024.0, int(rows[-1]['path_messages'])),
        '',
        '| minute | frames in | processed | track-only | dropped | rejected | surfels | RSS MB | median ms | p90 ms '
        '| ~path msgs | ~path poses |' + (' heap in use MB | freed, kept MB | map MB | keyframes MB |' if has_heap else ''),
        '|---|---|---|---|---|---|---|---|---|---|---|---|' + ('---|---|---|---|' if has_heap else '')]
    for i, r in enumerate(rows):
        lines.append('| %d | %d | %d | %d | %d | %d | %d | %.0f | %.1f | %.1f | %d | %d |' % (
            i + 1, r['frames_in'], r['frames_processed'], r['frames_track_only'], r['frames_dropped'],
            r['frames_rejected'], r['surfels'], r['rss_mb'], r['processing_median_ms'], r['processing_p90_ms'],
            r['path_messages'], r['path_poses_max']) + (' %.0f | %.0f | %.0f | %.0f |' % (
                r['heap_in_use_mb'], r['heap_free_held_mb'], r['map_memory_mb'], r['keyframes_memory_mb'])
                if has_heap else ''))
    tmp = a.md + '.tmp'
    with open(tmp, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    os.replace(tmp, a.md)


if __name__ == '__main__':
    main()
