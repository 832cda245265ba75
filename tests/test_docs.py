"""The documentation stays usable: the top README short (how to use the stack; measurements
live in docs/benchmarks.md), every relative link of the READMEs and docs/ resolving (files and
heading anchors), every measurement section dated with the command that reproduces it, and
commit subjects that `git log --oneline` can show."""
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README_MAX_LINES = 300
SUBJECT_MAX = 72
# the rule holds for commits authored from this time on (main was bae97b0 then; older subjects,
# on main or on branches still to merge, are history). Author time: a rebase or merge keeps it.
SUBJECTS_FROM = '2026-12-24T13:12:00+00:00'
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')
FENCE = re.compile(r'^```.*?^```', re.S | re.M)


def documents() -> list[Path]:
    found = [p for p in REPO.rglob('README.md')
             if not ({'.venv', 'install', 'build', 'log', '.git'} & set(p.relative_to(REPO).parts))
             and not any(part.startswith('.venv') for part in p.relative_to(REPO).parts)]
    return sorted(found + list((REPO / 'docs').glob('*.md')))


def anchors(path: Path) -> set[str]:
    """GitHub's heading anchors of a markdown file: lower case, punctuation dropped, spaces as
    hyphens."""
    out = set()
    for line in FENCE.sub('', path.read_text()).splitlines():
        m = re.match(r'#+\s+(.*)', line)
        if m:
            out.add(re.sub(r'[^\w\- ]', '', m.group(1).strip().lower()).replace(' ', '-'))
    return out


def test_the_readme_is_at_most_300_lines():
    n = len((REPO / 'README.md').read_text().splitlines())
    assert n <= README_MAX_LINES, f'README.md has {n} lines: move details to docs/'


def test_every_relative_link_resolves():
    docs = documents()
    assert REPO / 'README.md' in docs and REPO / 'docs' / 'benchmarks.md' in docs
    broken = []
    for doc in docs:
        for target in LINK.findall(FENCE.sub('', doc.read_text())):
            if re.match(r'[a-z]+:', target):          # http:, https:, mailto:
                continue
            file, _, anchor = target.partition('#')
            path = (doc.parent / file).resolve() if file else doc
            if not path.exists():
                broken.append(f'{doc.relative_to(REPO)}: {target}')
            elif anchor and path.suffix == '.md' and anchor not in anchors(path):
                broken.append(f'{doc.relative_to(REPO)}: {target} (no such heading)')
    assert not broken, '\n'.join(broken)


def test_the_link_check_sees_a_broken_link(tmp_path):
    doc = tmp_path / 'a.md'
    doc.write_text('# Top\n[ok](a.md#top) [bad](missing.md) [x](https://example.org)\n')
    targets = LINK.findall(doc.read_text())
    assert targets == ['a.md#top', 'missing.md', 'https://example.org']
    assert anchors(doc) == {'top'} and not (tmp_path / 'missing.md').exists()


def test_every_measurement_section_is_dated_and_names_its_command():
    text = (REPO / 'docs' / 'benchmarks.md').read_text()
    sections = re.split(r'^## ', text, flags=re.M)[1:]
    assert len(sections) >= 5
    for section in sections:
        title = section.splitlines()[0]
        assert re.search(r'20\d\d-\d\d-\d\d', section), f'{title}: no date'
        assert re.search(r'`(\./|python\s|bash\s|\.ci/)', section), f'{title}: no command'


def test_commit_subjects_are_at_most_72_characters():
    """Every commit authored from SUBJECTS_FROM on (older subjects were paragraphs; the evidence
    belongs in the body)."""
    from datetime import datetime
    since = datetime.fromisoformat(SUBJECTS_FROM).timestamp()
    run = subprocess.run(['git', 'log', '--format=%h%x00%at%x00%s', 'HEAD'], cwd=REPO,
                         capture_output=True, text=True)
    if run.returncode != 0:
        pytest.skip(f'no git history here: {run.stderr.strip()}')
    commits = [line.split('\0') for line in run.stdout.splitlines()]
    long = [f'{h} {subject}' for h, at, subject in commits
            if int(at) >= since and len(subject) > SUBJECT_MAX]
    assert not long, '\n'.join(long)
