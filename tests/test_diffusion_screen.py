"""D* is reported only where the MSD is diffusive over its fitting window (engines/plateaus.py):
a run too short to diffuse leaves it out and says from which t*max on a run has one."""
import math

import numpy as np
import pytest

from conftest import run_points, scene_dict
from granbrown.engines.plateaus import diffusion_fit_bias
from granbrown.errors import GranbrownError
from granbrown.parameters import Parameters

SYSTEM = {"dimension": 3, "mass_ratio": 0.01, "alpha": 0.5, "alpha_g": 0.99}


def test_the_fit_bias_is_the_fokker_planck_msd_s_own_and_vanishes_in_long_runs():
    p = Parameters(3, 0.01, 0.5, 0.99)
    short, paper, long = (diffusion_fit_bias(p, np.linspace(0, t, 41), 1.0) for t in (2.0, 10.0, 30.0))
    # Eq. (2.26) approaches its slope as 1 − e^{−t*}: a window from t*max/2 falls short by less than e^{−t*max/2}
    assert -1 < short < -0.1                 # half the window is still ballistic
    assert -math.exp(-5.0) < paper < 0       # the paper's t* = 10: about 0.1 %, below 10^5 trajectories' error
    assert abs(long) < math.exp(-15.0)


def test_a_run_too_short_to_diffuse_has_no_d_star_and_says_how_long_would_do(tmp_path):
    run = {"trajectories": 2000, "t_star_max": 1e-3, "samples": 20, "seed": 3}
    (pt,) = run_points(scene_dict("dsmc", SYSTEM, run, observe=("diffusion",)), tmp_path / "short")
    assert "reduced_diffusion" not in pt.scalars and "reduced_diffusion_stderr" not in pt.scalars
    assert pt.scalars["diffusion_ok"] is False
    assert "not yet diffusive" in pt.scalars["diffusion_reason"] and "run.t_star_max" in pt.scalars["diffusion_reason"]
    with pytest.raises(GranbrownError, match="not yet diffusive"):
        pt.scalar("reduced_diffusion")


def test_a_run_long_enough_keeps_its_d_star(tmp_path):
    run = {"trajectories": 2000, "t_star_max": 20.0, "samples": 20, "seed": 3}
    (pt,) = run_points(scene_dict("dsmc", SYSTEM, run, observe=("diffusion",)), tmp_path / "long")
    assert pt.scalars["diffusion_ok"] is True and np.isfinite(pt.scalars["reduced_diffusion"])
