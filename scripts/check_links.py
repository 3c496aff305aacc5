#!/usr/bin/python3
"""Checks that every relative link in the repository's Markdown points somewhere.

usage: check_links.py [--root DIR] [--junit FILE.xml]

Scans README.md and every *.md under docs/, bench/ and src/ (build spaces and
dot-folders skipped) for inline links and images, `[text](target)` and
`![alt](target)`, and reference definitions `[id]: target`, outside code spans
and fenced code blocks. A target with a scheme (http:, https:, mailto:) is not
checked; any other target must name an existing file or folder, relative to
the Markdown file (or to the repository root when it starts with `/`), and a
`#fragment` into a Markdown file must match one of its headings (GitHub's
anchors: lower case, punctuation dropped, spaces as hyphens, `-1`, `-2` for
repeats). A bare `#fragment` is checked against the file itself.

Prints one line per broken link (`FILE:LINE: ...`) and `links: N checked in M
files, K broken`; exits 1 when a link is broken, 0 otherwise. With --junit it
also writes a JUnit XML file with one test case (DocsLinks.RelativeLinksResolve)
that scripts/summarize_tests.py counts with the catkin tests.
"""
import argparse
import os
import re
import sys
import xml.etree.ElementTree as ET

SKIP_DIRS = {'build', 'devel', 'install', 'logs', 'node_modules', '__pycache__'}
SCAN_DIRS = ('docs', 'bench', 'src')
INLINE = re.compile(r'!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)')
REFDEF = re.compile(r'^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$')
HEADING = re.compile(r'^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$')
FENCE = re.compile(r'^\s{0,3}(```+|~~~+)')
SCHEME = re.compile(r'^[a-zA-Z][a-zA-Z0-9+.-]*:')


def markdown_files(root):
    files = []
    if os.path.isfile(os.path.join(root, 'README.md')):
        files.append(os.path.join(root, 'README.md'))
    for top in SCAN_DIRS:
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, top)):
            dirnames[:] = sorted(d for d in dirnames if d not in SKIP_DIRS and not d.startswith('.'))
            files.extend(os.path.join(dirpath, f) for f in sorted(filenames) if f.endswith('.md'))
    return files


def outside_fences(path):
    """(line number, line) of the lines outside fenced code blocks."""
    fence = None
    with open(path, encoding='utf-8') as f:
        for n, line in enumerate(f, 1):
            m = FENCE.match(line)
            if fence:
                if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence):
                    fence = None
                continue
            if m:
                fence = m.group(1)
                continue
            yield n, line


def text_lines(path):
    """(line number, text) outside fenced code blocks, with code spans blanked."""
    return [(n, re.sub(r'(`+)(.+?)\1', lambda c: ' ' * len(c.group(0)), line.rstrip('\n')))
            for n, line in outside_fences(path)]


def slug(heading):
    text = re.sub(r'!?\[([^\]]*)\]\([^)]*\)', r'\1', heading)  # a link's text stays
    text = text.replace('`', '').strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


_anchor_cache = {}


def anchors(path):
    if path not in _anchor_cache:
        found, seen = set(), {}
        for _, line in outside_fences(path):
            h = HEADING.match(line)
            if h:
                s = slug(h.group(2))
                k = seen.get(s, 0)
                seen[s] = k + 1
                found.add(s if k == 0 else '%s-%d' % (s, k))
        _anchor_cache[path] = found
    return _anchor_cache[path]


def check_target(md, target, root):
    """None when the target resolves, else why not."""
    if SCHEME.match(target):
        return None
    path, _, fragment = target.partition('#')
    if not path:
        resolved = md
    elif path.startswith('/'):
        resolved = os.path.join(root, path.lstrip('/'))
    else:
        resolved = os.path.join(os.path.dirname(md), path)
    resolved = os.path.normpath(resolved)
    if not os.path.exists(resolved):
        return 'no such file or folder: %s' % os.path.relpath(resolved, root)
    if fragment and resolved.endswith('.md') and os.path.isfile(resolved):
        if fragment.lower() not in anchors(resolved):
            return 'no heading for #%s in %s' % (fragment, os.path.relpath(resolved, root))
    return None


def write_junit(path, files, checked, broken):
    suite = ET.Element('testsuite', name='DocsLinks', tests='1', failures='1' if broken else '0', errors='0')
    case = ET.SubElement(suite, 'testcase', classname='DocsLinks', name='RelativeLinksResolve', time='0')
    if broken:
        failure = ET.SubElement(case, 'failure', message='%d broken links' % len(broken))
        failure.text = '\n'.join(broken)
    ET.SubElement(case, 'system-out').text = '%d links checked in %d files' % (checked, files)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + '.tmp'
    ET.ElementTree(suite).write(tmp, encoding='utf-8', xml_declaration=True)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description='Check the relative links of the Markdown files.')
    ap.add_argument('--root', default=os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
    ap.add_argument('--junit', help='also write a JUnit XML result here')
    args = ap.parse_args()
    root = os.path.abspath(args.root)
    files = markdown_files(root)
    checked, broken = 0, []
    for md in files:
        for n, line in text_lines(md):
            targets = [m.group(1) for m in INLINE.finditer(line)]
            ref = REFDEF.match(line)
            if ref:
                targets.append(ref.group(1))
            for target in targets:
                checked += 1
                why = check_target(md, target, root)
                if why:
                    broken.append('%s:%d: broken link (%s): %s' % (os.path.relpath(md, root), n, target, why))
    for b in broken:
        print(b)
    print('links: %d checked in %d files, %d broken' % (checked, len(files), len(broken)))
    if args.junit:
        write_junit(args.junit, len(files), checked, broken)
    return 1 if broken else 0


if __name__ == '__main__':
    sys.exit(main())
