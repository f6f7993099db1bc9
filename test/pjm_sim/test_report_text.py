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
