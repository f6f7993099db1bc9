"""The README stays short and true: quick start first, its commands and links exist, its tables generated."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / 'README.md').read_text()


def test_quick_start_comes_first_and_the_readme_stays_short():
    lines = README.splitlines()
    assert len(lines) <= 250, f'README.md has {len(lines)} lines; move detail into doc/'
    head = '\n'.join(lines[:40])
    assert 'make test' in head and 'make demo' in head, 'the quick start must be in the first 40 lines'


def test_interface_table_is_the_interface_module():
    from pjm_control.interface import interface_table

    assert interface_table() in README, 'README interface table is stale'


def test_every_linked_page_exists():
    links = re.findall(r'\]\(((?:doc|config|launch|benchmarks)/[^)#]+)', README)
    assert links, 'the README links into doc/'
    missing = [link for link in links if not (ROOT / link).exists()]
    assert not missing, f'README links to missing files: {missing}'
