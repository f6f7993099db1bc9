"""report.md's wording: a settling time that is the first state, another robot's own J_hat(0)."""

from __future__ import annotations

from pathlib import Path

from pjm_sim.report import NEVER, fmt_settling, init_text
from pjm_sim.run_config import RunConfig

ROOT = Path(__file__).resolve().parents[2]


def test_settling_at_the_first_state_says_from_the_start() -> None:
    assert fmt_settling(0.0, start=0.0) == 'from the start'
    assert fmt_settling(5.42, start=0.0) == '5.42 s'
    assert fmt_settling(None, start=0.0) == NEVER
    assert fmt_settling(0.0) == '0 s'


def test_another_robot_s_paper_init_is_its_own() -> None:
    youbot = RunConfig().controller
    assert init_text(youbot, 'paper') == 'paper'
    iiwa = RunConfig.load(ROOT / 'config' / 'robots' / 'kuka_iiwa.yaml').controller
    assert init_text(iiwa, 'paper').startswith("the robot's own")
    assert init_text(iiwa, 'zero') == 'zero'


def test_the_cli_summary_says_from_the_start_too() -> None:
    from pjm_sim.cli import _summary

    axes = {'x': 0.0, 'y': 5.42, 'z': None}
    report = {'scenario': 'identify', 'engine': 'core', 'init': 'paper', 'duration_s': 20.0, 'wall_time_s': 3.0,
              'settling_time_s': axes, 'final_abs_error_m': dict.fromkeys('xyz', 0.001),
              'rms_error_m': dict.fromkeys('xyz', 0.001), 'max_abs_joint_velocity': {'base_x': 0.6},
              'estimation_error_final': 0.1, 'p_deviation_max': 0.9}
    rows = _summary(report, Path('out')).splitlines()
    assert rows[3].startswith('| x | from the start |') and rows[4].startswith('| y | 5.42 |')
    assert rows[5].startswith(f'| z | {NEVER} |')
