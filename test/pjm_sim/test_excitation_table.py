"""The README's excitation table is made by a command that runs (here: one short row)."""

from __future__ import annotations

from pathlib import Path

from pjm_sim.excitation_table import ROWS, markdown_table, run_row


def test_one_short_row_gives_both_lines(tmp_path: Path) -> None:
    row = next(r for r in ROWS if r.scenario == 'identify' and not r.params)
    runs = run_row(row, out=tmp_path, duration=0.5)
    assert runs['none'][1]['excitation_window_s'] is None
    assert runs['nullspace'][1]['excitation_window_s'] is not None
    lines = markdown_table([(row, runs)]).splitlines()
    assert len(lines) == 4
    assert lines[2].startswith('| identify | none |') and lines[3].startswith('| identify | nullspace |')
    assert all(line.count('|') == lines[0].count('|') for line in lines)
