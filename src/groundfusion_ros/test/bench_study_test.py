#!/usr/bin/python3
"""The fusion study's report (bench/study/run_study.py), on synthetic results:
the table, and the paper's three claims checked the way the Definitions say
(claim 3: adaptive lower than odometry and fixed by more than 2 standard
errors of the per-seed differences); a partial report; merging two studies,
and a merge that would count a run twice; the truth_poses reference (its
odometry from the true base path, its row in no claim); the sweep's variants file
(bench/study/sweep.py), the extrinsic it passes and its results.json shared by
sweeps side by side; the rule of issue 30 (claims 4-6: adaptive no worse than
the better of fixed and visual, wheel_slip within 1.5x of visual, the map after a
lift) and the fault windows (bench/study/fault_windows.py); the yaw-error analysis (bench/study/yaw_error.py) on a
turn it over-estimates by a known fraction; the live-simulator latency
report (bench/slam/latency_report.py, run by run_latency.sh); the patterns study's
verdicts and map metrics (bench/study/run_patterns.py) on a synthetic map. No simulator or SLAM run: the
functions that turn results into the report are tested, not the runs."""
import argparse
import json
import os
import shutil
import sys
import tempfile
import unittest

import rostest

PKG = 'groundfusion_ros'
REPO = os.path.realpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', '..'))
sys.path.insert(0, os.path.join(REPO, 'bench', 'study'))
sys.path.insert(0, os.path.join(REPO, 'bench', 'slam'))
import fault_windows  # noqa: E402
import latency_report  # noqa: E402
import run_patterns  # noqa: E402
import run_study  # noqa: E402  (bench/study is not a Python package)
import sweep  # noqa: E402
import yaw_error  # noqa: E402

MODES = ['visual', 'odometry', 'fixed', 'adaptive', 'tight']


def _save_many(path, tag, n):
    for i in range(n):
        sweep.save_result(path, f'{tag}{i}/fixed', result(1.0 + i))


def result(map_mm, ate_cm=0.5, path_m=10.0, failures=0, ate_max_cm=None):
    return {
        'ate_m': ate_cm / 100.0, 'ate_max_m': (ate_max_cm if ate_max_cm is not None else 2 * ate_cm) / 100.0,
        'path_m': path_m, 'drift_pct': 0.3, 'failures': failures, 'lost': failures, 'recoveries': 0,
        'frames': 1000, 'median_ms': 40.0, 'map_mean_m': map_mm / 1000.0, 'map_p90_m': 3 * map_mm / 1000.0,
        'map_beyond_frac': 0.0, 'table_m': float('nan'),
    }


class StudyReportTest(unittest.TestCase):

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='bench_study_test_')
        self.args = argparse.Namespace(max_frames=0, code_version='test')

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def study(self, adaptive_minus_fixed, office=(-0.3, -0.31), visual_fails=('frame_drops', 'low_texture',
                                                                             'fast_turns')):
        """Results for every scenario, two seeds; adaptive - fixed per seed as given."""
        results, seeds_of = {}, {}
        for sc in run_study.ALL_SCENARIOS:
            seeds_of[sc] = [1, 2]
            diffs = office if sc == 'office_loop' else adaptive_minus_fixed.get(sc, (0.0, 0.0))
            for k, seed in enumerate(seeds_of[sc]):
                fixed = 4.0 + 0.5 * k
                results[(sc, seed, 'fixed')] = result(fixed)
                results[(sc, seed, 'adaptive')] = result(fixed + diffs[k])
                results[(sc, seed, 'odometry')] = result(15.0 + k)
                results[(sc, seed, 'tight')] = result(3.5)
                results[(sc, seed, 'visual')] = (result(10.0, ate_cm=50.0, ate_max_cm=120.0, failures=5)
                                                 if sc in visual_fails else result(6.0))
        return results, seeds_of

    def report(self, results, seeds_of, scenarios=None, modes=MODES, out=None):
        out = out or self.tmp
        scenarios = scenarios or run_study.ALL_SCENARIOS
        path = run_study.write_report(out, results, scenarios, modes, seeds_of, {}, self.args)
        with open(path) as f:
            return f.read()

    def claim(self, text, number):
        lines = [l for l in text.splitlines() if l.startswith('%d. ' % number)]
        self.assertTrue(lines, 'no claim %d in the report' % number)
        return lines

    def test_claims_hold_when_the_numbers_say_so(self):
        results, seeds_of = self.study({'frame_drops': (-0.5, -0.52), 'pedestrians': (-0.2, -0.21),
                                        'low_texture': (-1.0, -1.1)})
        text = self.report(results, seeds_of)
        self.assertIn('**holds** (3 of 6: frame_drops, low_texture, fast_turns)', self.claim(text, 1)[0])
        for line in self.claim(text, 2):
            self.assertIn('loses tracking in no difficult scenario: **holds**', line)
        c3 = self.claim(text, 3)[0]
        self.assertIn('on office_loop: **holds**', c3)
        self.assertIn('on at least half of the difficult scenarios: **holds** (3 of 6: frame_drops, '
                      'pedestrians, low_texture)', c3)
        # The table and the per-seed table carry the numbers.
        self.assertIn('| office_loop | 2 | adaptive |', text)
        self.assertIn('| frame_drops | 1 | 10.0 | 15.0 | 4.0 | 3.5 | 3.5 |', text)
        # The JSON beside it has every run.
        with open(os.path.join(self.tmp, 'fusion_study.json')) as f:
            self.assertEqual(len(json.load(f)), len(results))

    def test_the_rule_of_issue_30_is_checked_on_every_scenario(self):
        results, seeds_of = self.study({})
        # wheel_slip: adaptive as good as visual, fixed worse; empty_hall: adaptive worse than fixed by ATE.
        for seed in (1, 2):
            results[('wheel_slip', seed, 'adaptive')]['ate_m'] = 0.0006
            results[('wheel_slip', seed, 'visual')] = result(1.0, ate_cm=0.055)
            results[('wheel_slip', seed, 'fixed')]['ate_m'] = 0.0018
            results[('empty_hall', seed, 'adaptive')]['ate_m'] = 0.0051 + 0.0001 * seed
            results[('empty_hall', seed, 'fixed')]['ate_m'] = 0.0040
        results[('kidnapped', 1, 'adaptive')].update(map_mean_before_lift_m=0.0041, lift_named=True)
        text = self.report(results, seeds_of)
        self.assertIn('does not hold** (8 of 9; worse on: empty_hall (vs fixed))', self.claim_prefix(text, '4a.'))
        self.assertIn('**holds**', self.claim(text, 5)[0])
        self.assertIn('adaptive 0.06 cm, visual 0.06 cm, fixed 0.18 cm', self.claim(text, 5)[0])
        self.assertIn('**holds** (kidnapped seed 1: 4.10 mm before, 4.00 mm after, lift named)', self.claim(text, 6)[0])
        results[('kidnapped', 1, 'adaptive')]['map_mean_m'] = 0.0060  # the lift spoilt the map
        self.assertIn('does not hold', self.claim(self.report(results, seeds_of), 6)[0])

    def claim_prefix(self, text, prefix):
        lines = [l for l in text.splitlines() if l.startswith(prefix)]
        self.assertTrue(lines, 'no %s in the report' % prefix)
        return lines[0]

    def test_fault_windows_matches_the_named_states_to_the_injected_faults(self):
        windows = fault_windows.windows([{'timestamp': str(i / 10), 'faults': f} for i, f in enumerate(
            ['-', 'stuck', 'stuck', '-', 'wheel_slip+visual_degenerate', '-'])], 'stuck')
        self.assertEqual(windows, [(0.1, 0.2, 2)])
        self.assertEqual(fault_windows.windows([{'timestamp': '0', 'faults': '-'}], 'lifted'), [])

    def test_a_difference_within_the_seed_noise_is_a_tie(self):
        # office_loop: lower by the mean (-0.25) but the seeds disagree (-0.6, +0.1):
        # the mean is less than 2 standard errors, so claim 3 does not hold there.
        results, seeds_of = self.study({'frame_drops': (-0.88, 0.44), 'pedestrians': (0.01, -0.15),
                                        'low_texture': (-3.35, 0.23)}, office=(-0.6, 0.1))
        text = self.report(results, seeds_of)
        c3 = self.claim(text, 3)[0]
        self.assertIn('on office_loop: **does not hold**', c3)
        self.assertIn('**does not hold** (0 of 6: none)', c3)
        self.assertIn('By the means alone, ignoring the noise: office_loop, frame_drops, pedestrians, '
                      'low_texture.', c3)
        numbers = [l for l in text.splitlines() if l.startswith('   Map mean mm, adaptive / fixed / odometry')]
        self.assertEqual(len(numbers), 1)
        self.assertIn('frame_drops 4.03 / 4.25 / 15.50 (-0.88, +0.44)', numbers[0])

    def test_claim_3_needs_the_odometry_mode_beaten_too(self):
        results, seeds_of = self.study({}, office=(-0.3, -0.31))
        for seed in (1, 2):
            results[('office_loop', seed, 'odometry')] = result(1.0)  # odometry alone is better
        c3 = self.claim(self.report(results, seeds_of), 3)[0]
        self.assertIn('on office_loop: **does not hold**', c3)

    def test_lost_tracking_and_ate_over_one_percent_break_claim_2(self):
        results, seeds_of = self.study({})
        results[('pedestrians', 2, 'adaptive')] = result(4.0, ate_cm=29.5, ate_max_cm=60.0)
        lines = self.claim(self.report(results, seeds_of), 2)
        adaptive = [l for l in lines if '`adaptive`' in l][0]
        self.assertIn('**does not hold** (lost in: pedestrians)', adaptive)
        self.assertIn('over 1 %: pedestrians 1.50 %', adaptive)  # ATE (0.5 + 29.5) / 2 cm over 10 m
        tight = [l for l in lines if '`tight`' in l][0]
        self.assertIn('**holds** (lost in: none)', tight)

    def test_a_partial_report_does_not_claim_anything_about_scenarios_not_run(self):
        results, seeds_of = self.study({})
        office_only = {k: v for k, v in results.items() if k[0] == 'office_loop'}
        text = self.report(office_only, {'office_loop': [1, 2]}, scenarios=['office_loop'])
        self.assertNotIn('0 of 0', text)
        self.assertFalse([l for l in text.splitlines() if l.startswith('1. ')], 'claim 1 without a difficult scenario')
        c3 = self.claim(text, 3)[0]
        self.assertIn('on office_loop: **holds**', c3)
        self.assertIn('not measured (no difficult scenario in this study)', c3)

    def test_merge_joins_studies_and_refuses_a_run_counted_twice(self):
        results, seeds_of = self.study({'frame_drops': (-0.5, -0.52)})
        a = os.path.join(self.tmp, 'a')
        b = os.path.join(self.tmp, 'b')
        for d, keep in ((a, lambda k: k[0] == 'frame_drops'), (b, lambda k: k[0] != 'frame_drops')):
            os.makedirs(d)
            part = {k: v for k, v in results.items() if keep(k)}
            scen = sorted({k[0] for k in part})
            self.args.code_version = os.path.basename(d) + 'code' + (' (= b1)' if d == b else '')
            run_study.write_report(d, part, scen, MODES, {s: [1, 2] for s in scen}, {}, self.args)
        out = os.path.join(self.tmp, 'merged')
        merged = argparse.Namespace(merge=[os.path.join(a, 'fusion_study.json'), os.path.join(b, 'fusion_study.json')],
                                    out=out, max_frames=0, code_version='unused')
        run_study.merge_reports(merged)
        with open(os.path.join(out, 'fusion_study.md')) as f:
            text = f.read()
        self.assertIn('code acode / bcode (= b1)). Values', text)  # the merged studies' versions, not this checkout's
        with open(os.path.join(out, 'fusion_study.json')) as f:
            self.assertEqual(len(json.load(f)), len(results))
        self.assertIn('**holds** (3 of 6', self.claim(text, 1)[0])
        # The same study twice: a run would count twice.
        merged.merge = [os.path.join(a, 'fusion_study.json')] * 2
        with self.assertRaises(SystemExit) as cm:
            run_study.merge_reports(merged)
        self.assertIn('is in two of the merged studies', str(cm.exception))
        # A file that is not a study.
        bad = os.path.join(self.tmp, 'bad.json')
        with open(bad, 'w') as f:
            f.write('{not json')
        merged.merge = [bad]
        with self.assertRaises(SystemExit) as cm:
            run_study.merge_reports(merged)
        self.assertIn('cannot read %s' % bad, str(cm.exception))

    def test_truth_poses_is_a_reference_row_in_no_claim(self):
        results, seeds_of = self.study({'frame_drops': (-0.5, -0.52)})
        claims = [self.claim(self.report(results, seeds_of), n) for n in (1, 2, 3)]
        for sc in run_study.ALL_SCENARIOS:
            for seed in seeds_of[sc]:
                # Better than every mode: it must not enter the claims.
                results[(sc, seed, 'truth_poses')] = result(0.4, ate_cm=0.001)
        text = self.report(results, seeds_of, modes=MODES + ['truth_poses'])
        self.assertIn('| office_loop | 2 | truth_poses | 0.00 |', text)
        self.assertIn('Map mean mm of each seed (visual / odometry / fixed / adaptive / tight / truth_poses)', text)
        self.assertEqual(claims, [self.claim(text, n) for n in (1, 2, 3)])

    def test_truth_odometry_is_the_true_base_path_from_its_first_pose(self):
        import math
        yaw0 = math.radians(30.0)
        path = [(0.0, 1.7, 2.0, yaw0), (0.1, 1.7 + 0.02 * math.cos(yaw0), 2.0 + 0.02 * math.sin(yaw0), yaw0),
                (0.2, 1.7, 2.0, yaw0 + 3.0)]  # a turn through +-pi
        ds = os.path.join(self.tmp, 'ds')
        os.makedirs(os.path.join(ds, 'rgb'))
        with open(os.path.join(ds, 'groundtruth_base.txt'), 'w') as f:
            f.write('# t tx ty tz qx qy qz qw\n')
            for t, x, y, yaw in path:
                f.write('%.6f %.9f %.9f 0 0 0 %.12f %.12f\n' % (t, x, y, math.sin(yaw / 2), math.cos(yaw / 2)))
        for name in ('odometry.txt', 'rgb.txt'):
            with open(os.path.join(ds, name), 'w') as f:
                f.write('0.0 9 9 9\n')
        rows = run_study.truth_odometry(os.path.join(ds, 'groundtruth_base.txt'))
        expected = [(0.0, 0.0, 0.0, 0.0), (0.1, 0.02, 0.0, 0.0), (0.2, 0.0, 0.0, 3.0)]
        for r, e in zip(rows, expected):
            for a, b in zip(r, e):
                self.assertAlmostEqual(a, b, places=9)
        td = run_study.truth_dataset(ds)
        self.assertTrue(os.path.islink(os.path.join(td, 'rgb.txt')))
        self.assertTrue(os.path.isdir(os.path.join(td, 'rgb')))
        self.assertFalse(os.path.islink(os.path.join(td, 'odometry.txt')))
        with open(os.path.join(td, 'odometry.txt')) as f:
            self.assertIn('0.100000 0.020000000 0.000000000 0.000000000', f.read())
        # A tilted base cannot be written as planar odometry: refused by name.
        with open(os.path.join(ds, 'groundtruth_base.txt'), 'a') as f:
            f.write('0.3 1.7 2.0 0 0.01 0 0 1\n')
        with self.assertRaises(SystemExit) as cm:
            run_study.truth_odometry(os.path.join(ds, 'groundtruth_base.txt'))
        self.assertIn('groundtruth_base.txt:5: not a planar base pose', str(cm.exception))
        # A dataset without the true base path (not the simulator's): named.
        os.remove(os.path.join(ds, 'groundtruth_base.txt'))
        with self.assertRaises(SystemExit) as cm:
            run_study.truth_dataset(ds)
        self.assertIn('groundtruth_base.txt: missing', str(cm.exception))


    def test_sweep_variants_are_checked_against_the_fusion_config(self):
        path = os.path.join(self.tmp, 'variants.yaml')

        def variants(text):
            with open(path, 'w') as f:
                f.write(text)
            return sweep.load_variants(path)

        def refused(text, message):
            with self.assertRaises(SystemExit) as cm:
                variants(text)
            self.assertIn(message, str(cm.exception))

        v = variants('fixed: {mode: fixed}\nw6: {mode: adaptive, weight_min: 0.6, extrinsic: true}\n')
        self.assertEqual(sorted(v), ['fixed', 'w6'])
        # A key the fusion: block does not have (a typo) is refused by name, as is
        # a variant without a mode, a file that is not a mapping, and one that is
        # not YAML.
        refused('a: {mode: fixed, wieght_min: 0.6}\n', "variant 'a': unknown keys wieght_min")
        refused('a: {weight_min: 0.6}\n', "variant 'a' needs a mapping with a 'mode'")
        refused('- fixed\n', 'expected a mapping of variant names')
        refused('a: {mode: fixed\n', 'cannot read ' + path)
        # Tracking keys: a block and key of config/tracking.yaml, else named.
        v = variants('r: {mode: visual, tracking: {tracker: {w_rgb: 0.2}}}\n')
        self.assertEqual(v['r']['tracking'], {'tracker': {'w_rgb': 0.2}})
        refused('r: {mode: visual, tracking: {trackr: {w_rgb: 0.2}}}\n',
                "no block 'trackr' in config/tracking.yaml")
        refused('r: {mode: visual, tracking: {tracker: {w_rbg: 0.2}}}\n',
                'unknown keys w_rbg in the tracker: block')
        # The extrinsic: the dataset's true mount, a given block, or the default.
        self.assertEqual(sweep.extrinsic_args('/d', {'extrinsic': True}),
                         ['--extrinsic', '/d/extrinsics.yaml:true_T_B_C'])
        self.assertEqual(sweep.extrinsic_args('/d', {'extrinsic': 'f.yaml:x'}), ['--extrinsic', 'f.yaml:x'])
        self.assertEqual(sweep.extrinsic_args('/d', {'mode': 'fixed'}), [])

    def test_sweep_results_of_sweeps_sharing_a_work_folder_are_merged(self):
        """Two sweeps on one work folder (one per seed, side by side) each hold the
        results.json they read at their start; a run each saves keeps the other's."""
        import multiprocessing
        path = os.path.join(self.tmp, 'results.json')
        with open(path, 'w') as f:
            json.dump({'old/fixed': result(1.0)}, f)
        # Sequential, from a stale view: the file's runs are merged, not replaced.
        merged = sweep.save_result(path, 'a/fixed', result(2.0))
        self.assertEqual(sorted(merged), ['a/fixed', 'old/fixed'])
        sweep.save_result(path, 'b/fixed', result(3.0))
        with open(path) as f:
            on_disk = json.load(f)
        self.assertEqual(sorted(on_disk), ['a/fixed', 'b/fixed', 'old/fixed'])
        self.assertAlmostEqual(on_disk['b/fixed']['map_mean_m'], 3e-3)
        # Concurrent: two processes saving 25 runs each lose none.
        procs = [multiprocessing.Process(target=_save_many, args=(path, tag, 25)) for tag in 'xy']
        for p in procs:
            p.start()
        for p in procs:
            p.join(60)
            self.assertEqual(p.exitcode, 0)
        with open(path) as f:
            on_disk = json.load(f)
        self.assertEqual(len(on_disk), 3 + 50)
        self.assertEqual([k for k in os.listdir(self.tmp) if k.endswith('.tmp')], [])
        # A corrupt results.json is refused by name, and left as it was.
        with open(path, 'w') as f:
            f.write('{"a": ')
        with self.assertRaises(SystemExit) as cm:
            sweep.save_result(path, 'c/fixed', result(1.0))
        self.assertIn('cannot read ' + path, str(cm.exception))
        with open(path) as f:
            self.assertEqual(f.read(), '{"a": ')

    def test_latency_report(self):
        """run_latency.sh's report: each demo run's row, the median over the runs
        (of the values a run has), the counts of runs that dropped frames or fell
        behind real time, '-' for a run without results.json; a folder without a
        summary.json is refused by name before anything is written."""
        def demo(name, synced, dropped, track_only, rtf, ate_cm=None):
            d = os.path.join(self.tmp, name)
            os.makedirs(d)
            summary = {k: None for k in latency_report.KEYS}
            summary.update(frames_in=synced - dropped, frames_processed=synced - dropped,
                           frames_track_only=track_only, frames_dropped=dropped, frames_rejected=0,
                           failures=0, latency_median_s=0.067, latency_p90_s=0.1,
                           processing_median_s=0.02, processing_p90_s=0.056,
                           realtime_factor_achieved=rtf)
            with open(os.path.join(d, 'summary.json'), 'w') as f:
                json.dump(summary, f)
            if ate_cm is not None:
                with open(os.path.join(d, 'results.json'), 'w') as f:
                    json.dump({'ate_rmse_cm': ate_cm, 'octomap_precision': 1.0, 'octomap_recall': 0.98}, f)
            return d

        runs = [demo('r1', 1700, 0, 1000, 1.0, 0.24), demo('r2', 1710, 12, 1100, 0.97, 0.30),
                demo('r3', 1704, 0, 1090, 0.996)]
        out = os.path.join(self.tmp, 'out')
        os.makedirs(out)
        latency_report.main([out, '1.0 1.0 1.0', '2.0 2.0 2.0'] + runs)
        with open(os.path.join(out, 'slam_latency.md')) as f:
            md = f.read()
        rows = [line for line in md.splitlines() if line.startswith('| ')][1:]
        self.assertEqual(len(rows), 4)
        # run 2: 1710 synchronised, 1698 processed, 598 of them fused, 12 dropped.
        self.assertTrue(rows[1].startswith('| 2 | 1710 | 1698 | 598 | 12 | 0 | 0 | 67 / 100 | 20 / 56 | 0.30 | 0.970 |'),
                        rows[1])
        self.assertIn('| 0.24 |', rows[0])
        self.assertIn('| - | 0.996 |', rows[2])  # no results.json: no ATE
        # The median row is each column's median (frames in 1700 / 1698 / 1704 -> 1700,
        # dropped 0), the ATE that of the two runs that have one.
        self.assertTrue(rows[3].startswith('| median | 1700 | 1700 | 610 | 0 |'), rows[3])
        self.assertIn('| 0.27 | 0.996 |', rows[3])
        self.assertIn('Runs that dropped a frame: 1 of 3.', md)
        self.assertIn('(factor >= 0.995): 2 of 3.', md)
        with open(os.path.join(out, 'slam_latency.json')) as f:
            self.assertEqual(json.load(f)['median']['frames_dropped'], 0)
        # A folder that is not a demo run: named, and the report is left as it was.
        empty = os.path.join(self.tmp, 'not_a_run')
        os.makedirs(empty)
        with self.assertRaises(SystemExit) as cm:
            latency_report.main([out, '1', '2', runs[0], empty])
        self.assertIn(os.path.join(empty, 'summary.json') + ' not found', str(cm.exception))
        with open(os.path.join(out, 'slam_latency.md')) as f:
            self.assertEqual(f.read(), md)
        with open(os.path.join(empty, 'summary.json'), 'w') as f:
            f.write('{not json')
        with self.assertRaises(SystemExit) as cm:
            latency_report.main([out, '1', '2', empty])
        self.assertIn('cannot read ' + os.path.join(empty, 'summary.json'), str(cm.exception))


    def test_yaw_error_separates_the_turns_from_the_straights(self):
        # The camera looks along world x (optical z = world x, x = -y, y = -z),
        # drives 30 frames, turns 40 frames at 10 mrad per frame, drives 30 more.
        # The run over-estimates the turn by 1 % and drifts +5 urad per straight frame.
        import math
        import numpy as np
        R0 = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

        def rz(a):
            return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0],
                             [0.0, 0.0, 1.0]])

        def quat(R):  # R -> x y z w (R is a rotation about z times R0: no half turn here)
            w = math.sqrt(max(0.0, 1.0 + np.trace(R))) / 2.0
            return ((R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                    (R[1, 0] - R[0, 1]) / (4 * w), w)

        ds, run = os.path.join(self.tmp, 'ds'), os.path.join(self.tmp, 'run')
        os.makedirs(ds)
        os.makedirs(run)
        heading, err, pos = 0.0, 0.0, np.zeros(3)
        T0 = None
        with open(os.path.join(ds, 'groundtruth.txt'), 'w') as gt, \
                open(os.path.join(run, 'trajectory.txt'), 'w') as est:
            gt.write('# t tx ty tz qx qy qz qw\n')
            for k in range(100):
                if k > 0:
                    if 30 <= k < 70:
                        heading += 0.01
                        err += 0.0001
                    else:
                        err += 5e-6
                        pos = pos + 0.005 * np.array([math.cos(heading), math.sin(heading), 0.0])
                T = np.eye(4)
                T[:3, :3] = rz(heading) @ R0
                T[:3, 3] = pos + np.array([0.0, 0.0, 1.6])
                E = T.copy()
                E[:3, :3] = rz(err) @ T[:3, :3]
                if T0 is None:
                    T0 = T
                L = np.linalg.inv(T0) @ E  # the run's world is its first camera
                t = k / 30.0
                gt.write('%.6f %.9f %.9f %.9f %.12f %.12f %.12f %.12f\n' % ((t, *T[:3, 3], *quat(T[:3, :3]))))
                est.write('%.6f %.9f %.9f %.9f %.12f %.12f %.12f %.12f\n' % ((t, *L[:3, 3], *quat(L[:3, :3]))))
        r = yaw_error.analyse(yaw_error.read_poses(os.path.join(ds, 'groundtruth.txt')), run,
                              np.array([0.0, 0.0, 1.0]), 0.002)
        self.assertEqual(r['frames'], 100)
        self.assertEqual(r['turn_frames'], 40)
        self.assertAlmostEqual(r['turned_rad'], 0.4, places=9)
        self.assertAlmostEqual(r['per_turn_urad'], 100.0, places=3)
        self.assertAlmostEqual(r['per_turn_pct'], 1.0, places=5)
        self.assertAlmostEqual(r['per_straight_urad'], 5.0, places=3)
        self.assertAlmostEqual(r['final_mrad'], 4.0 + 59 * 0.005, places=5)
        out = os.path.join(self.tmp, 'yaw.md')
        yaw_error.main([ds, run, '--out', out])
        with open(out) as f:
            table = f.read()
        self.assertIn('| %s | 100 | 0.400 |' % run, table)
        self.assertIn('| 40 | +100.0 | +1.000 | +5.00 |', table)
        # A run on another dataset (no common timestamp) and a broken line: named.
        other = os.path.join(self.tmp, 'other')
        os.makedirs(other)
        with open(os.path.join(other, 'trajectory.txt'), 'w') as f:
            f.write('100.0 0 0 0 0 0 0 1\n200.0 0 0 0 0 0 0 1\n')
        with self.assertRaises(SystemExit) as cm:
            yaw_error.main([ds, other])
        self.assertIn(other + ': fewer than 2', str(cm.exception))
        with open(os.path.join(other, 'trajectory.txt'), 'w') as f:
            f.write('0.0 0 0 0 0 0 1\n')
        with self.assertRaises(SystemExit) as cm:
            yaw_error.main([ds, other])
        self.assertIn(os.path.join(other, 'trajectory.txt') + ':1: expected 8 columns', str(cm.exception))

    def test_patterns_verdicts_follow_the_noise_rule(self):
        # P2 - P1 per seed; lower is better.
        self.assertEqual(run_patterns.verdict([-1.0, -1.1, -0.9], True)[0], '**holds**')
        self.assertEqual(run_patterns.verdict([1.0, 1.1, 0.9], True)[0], '**contradicted**')
        self.assertEqual(run_patterns.verdict([-1.0, 1.2, -0.1], True)[0], 'tie')
        self.assertEqual(run_patterns.verdict([1.0, 1.1, 0.9], False)[0], '**holds**')  # higher is better
        self.assertTrue(run_patterns.verdict([-1.0], True)[0].startswith('not measured'))
        self.assertTrue(run_patterns.verdict([float('nan'), -1.0], True)[0].startswith('not measured'))

    def test_patterns_map_metrics_on_a_synthetic_map(self):
        """A 2 x 1 m floor mapped at t = 0 s over its western half and at t = 100 s over
        all of it 3 mm higher where it overlaps: coverage of the free cells, the
        self-misalignment 3 mm; frames adding little are counted."""
        import numpy as np
        d = os.path.join(self.tmp, 'data')
        out = os.path.join(self.tmp, 'run')
        os.makedirs(d)
        os.makedirs(out)
        # The planning grid: 2 x 1 m at 5 cm from (10, 20), its eastern 0.5 m occupied.
        w, h = 40, 20
        img = np.full((h, w), 254, np.uint8)
        img[:, 30:] = 0
        with open(os.path.join(self.tmp, 'grid.pgm'), 'wb') as f:
            f.write(b'P5\n%d %d\n255\n' % (w, h) + img[::-1].tobytes())
        plan = {'grid_resolution_m': 0.05, 'grid_width': w, 'grid_height': h, 'grid_origin_m': [10.0, 20.0],
                'grid_pgm': os.path.join(self.tmp, 'grid.pgm')}
        self.assertEqual(len(run_patterns.free_floor_cells(plan)), 15 * 10)
        # The map (in the world frame: identity trajectories), 1 cm spacing.
        xs, ys = np.meshgrid(np.arange(10.005, 12.0, 0.01), np.arange(20.005, 21.0, 0.01))
        first = np.stack([xs.ravel(), ys.ravel()], 1)
        first = first[first[:, 0] < 10.8]                  # 0.8 m seen at t = 0
        later = np.stack([xs.ravel(), ys.ravel()], 1)
        later = later[later[:, 0] >= 10.5]                 # 10.5-12 m at t = 100, 3 mm up
        pts = np.concatenate([np.c_[first, np.zeros(len(first))], np.c_[later, np.full(len(later), 0.003)]])
        ts = np.concatenate([np.zeros(len(first)), np.full(len(later), 100.0)])
        dt = np.dtype([('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('nx', '<f4'), ('ny', '<f4'), ('nz', '<f4'),
                       ('first_seen_s', '<f4')])
        a = np.zeros(len(pts), dt)
        a['x'], a['y'], a['z'], a['nz'], a['first_seen_s'] = pts[:, 0], pts[:, 1], pts[:, 2], 1.0, ts
        with open(os.path.join(out, 'map.ply'), 'wb') as f:
            f.write(('ply\nformat binary_little_endian 1.0\nelement vertex %d\n' % len(a)).encode())
            for n in dt.names:
                f.write(('property float %s\n' % n).encode())
            f.write(b'end_header\n' + a.tobytes())
        for name in ('groundtruth.txt',):
            with open(os.path.join(d, name), 'w') as f:
                for k, (x, y) in enumerate([(10, 20), (11, 20), (11, 21), (10, 21.5)]):
                    f.write('%d %f %f 1.0 0 0 0 1\n' % (k, x, y))
        shutil.copy(os.path.join(d, 'groundtruth.txt'), os.path.join(out, 'trajectory.txt'))
        m = run_patterns.map_metrics(d, out, plan)
        self.assertAlmostEqual(m['coverage_pct'], 100.0, delta=0.1)   # every free cell has floor
        self.assertAlmostEqual(m['covered_m2'], 1.5, delta=0.01)
        self.assertAlmostEqual(m['self_mm'], 3.0, delta=0.05)
        self.assertGreater(m['self_pairs'], 1000)
        # Only x < 10.5 mapped: a third of the free cells.
        keep = a['x'] < 10.5
        with open(os.path.join(out, 'map.ply'), 'wb') as f:
            f.write(('ply\nformat binary_little_endian 1.0\nelement vertex %d\n' % keep.sum()).encode())
            for n in dt.names:
                f.write(('property float %s\n' % n).encode())
            f.write(b'end_header\n' + a[keep].tobytes())
        self.assertAlmostEqual(run_patterns.map_metrics(d, out, plan)['coverage_pct'], 100.0 / 3, delta=0.1)
        with open(os.path.join(out, 'frames.csv'), 'w') as f:
            f.write('frame,status,fused,created\n0,ok,0,1000\n1,ok,990,10\n2,ok,900,100\n3,rejected,0,0\n')
        self.assertAlmostEqual(run_patterns.frame_metrics(out)['low_novelty_pct'], 100.0 / 3, places=6)


if __name__ == '__main__':
    rostest.rosrun(PKG, 'bench_study', StudyReportTest)
