#!/usr/bin/python3
"""Counts test cases in the catkin JUnit results and prints `N passed, N failed`.

Each test case is counted once:
  - gtest-*.xml (catkin_add_gtest) and rosunit-*.xml (the test node of a rostest):
    every <testcase>, by its outcome;
    a rosunit file without any test case (the test node died) is one failure;
  - rostest-*.xml is rostest's wrapper around a rosunit file: it is not counted when
    it passed, but a failing wrapper (test node crashed, time limit, no result file)
    counts as one failure.
Exits 1 on any failure or error, 2 when no test ran, 0 otherwise.
"""
import glob
import os
import sys
import xml.etree.ElementTree as ET


def outcome(case):
    if case.find('failure') is not None or case.find('error') is not None:
        return 'failed'
    if case.find('skipped') is not None or case.get('result') == 'skipped':
        return 'skipped'
    return 'passed'


def main(results_root):
    counts = {'passed': 0, 'failed': 0, 'skipped': 0}
    failures = []
    files = sorted(glob.glob(os.path.join(results_root, '*', 'test_results', '*', '*.xml')))
    for path in files:
        name = os.path.basename(path)
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as e:
            counts['failed'] += 1
            failures.append('%s: unreadable JUnit XML (%s)' % (path, e))
            continue
        cases = root.iter('testcase')
        if name.startswith('rostest-'):
            for case in cases:
                if outcome(case) == 'failed':
                    counts['failed'] += 1
                    failures.append('%s: %s' % (name, case.get('name')))
            continue
        cases = list(cases)
        if not cases and name.startswith('rosunit-'):
            # A rostest whose test node died before reporting anything.
            counts['failed'] += 1
            failures.append('%s: no test case reported (the test node died?)' % name)
            continue
        for case in cases:
            o = outcome(case)
            counts[o] += 1
            if o == 'failed':
                failures.append('%s: %s.%s' % (name, case.get('classname'), case.get('name')))
    for f in failures:
        print('FAILED: ' + f)
    line = '%d passed, %d failed' % (counts['passed'], counts['failed'])
    if counts['skipped']:
        line += ', %d skipped' % counts['skipped']
    print(line)
    if counts['failed']:
        return 1
    if counts['passed'] + counts['skipped'] == 0:
        print('no test ran', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else 'build'))
