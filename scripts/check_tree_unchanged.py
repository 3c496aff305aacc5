#!/usr/bin/python3
"""A build and a test run must leave the source tree as they found it (no
rewritten committed file, no file written beside the sources).

usage: check_tree_unchanged.py --save FILE          (before: record `git status`)
       check_tree_unchanged.py --compare FILE [--junit OUT.xml]   (after)

Compares `git status --porcelain` (tracked changes and untracked, not ignored,
files) with the one recorded before, so that a developer's own uncommitted
edits are no failure. Outside a git checkout (or without git) it says so and
passes. --compare prints the new or changed entries and exits 1 when there are
any; with --junit it also writes one JUnit test case (TreeUnchanged) that
scripts/summarize_tests.py counts.
"""
import argparse
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))


def status():
    """The porcelain status lines, or None outside a git checkout."""
    try:
        r = subprocess.run(['git', '-C', ROOT, 'status', '--porcelain', '--untracked-files=all'],
                           capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if r.returncode != 0:
        return None
    return sorted(line for line in r.stdout.splitlines() if line.strip())


def write_junit(path, changed, note):
    suite = ET.Element('testsuite', name='TreeUnchanged', tests='1', failures='1' if changed else '0', errors='0')
    case = ET.SubElement(suite, 'testcase', classname='TreeUnchanged', name='BuildAndTestsLeaveTheTree', time='0')
    if changed:
        failure = ET.SubElement(case, 'failure', message='%d files changed by the build or the tests' % len(changed))
        failure.text = '\n'.join(changed)
    ET.SubElement(case, 'system-out').text = note
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + '.tmp'
    ET.ElementTree(suite).write(tmp, encoding='utf-8', xml_declaration=True)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument('--save', metavar='FILE')
    g.add_argument('--compare', metavar='FILE')
    ap.add_argument('--junit', metavar='OUT.xml')
    a = ap.parse_args()
    now = status()
    if a.save:
        with open(a.save, 'w') as f:
            f.write('\n'.join(now) + '\n' if now is not None else '# not a git checkout\n')
        return 0
    try:
        with open(a.compare) as f:
            before = [line.rstrip('\n') for line in f if line.strip()]
    except OSError as e:
        sys.exit('check_tree_unchanged.py: %s: %s (run --save before the build)' % (a.compare, e))
    if now is None or before == ['# not a git checkout']:
        changed, note = [], 'not a git checkout: nothing to compare'
    else:
        changed = sorted(set(now) - set(before))
        note = '%d entries of git status before, %d after' % (len(before), len(now))
    if changed:
        print('check_tree_unchanged.py: the build or the tests changed the source tree:')
        for line in changed:
            print('  ' + line)
    if a.junit:
        write_junit(a.junit, changed, note)
    return 1 if changed else 0


if __name__ == '__main__':
    sys.exit(main())
