"""plan's options reach the planner they name (issue 16: options silently ignored)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gough_pin
from gough_pin.cli import main
from gough_pin.design.joint_information import JointCandidateSet
from gough_pin.design.planner import make_candidates, plan
from gough_pin.errors import DesignError
from gough_pin.measurement.simulation import NoiseModel

GEOMETRY = Path(__file__).resolve().parent / "geometries" / "small_instrument.yaml"


@pytest.fixture(scope="module")
def platform():
    return gough_pin.load_platform(str(GEOMETRY))


def test_the_noise_reaches_the_joint_plan(platform):
    """The joint plan maximises log det of the information whitened by the given noise: its
    design is at least as good as the paper-noise plan's under that noise, and not as good
    under the paper's (each plan wins on its own noise), so the noise was used."""
    pool = make_candidates(platform, "random:60", seed=3)
    angles = NoiseModel(angle_rad=np.radians(0.2))  # 20x the paper's angle noise
    paper, tilted = (plan(platform, 10, candidates=pool, information="gls", noise=noise,
                          continuous_certificate=False) for noise in (None, angles))

    def log_det(poses, noise):
        factors = JointCandidateSet.from_poses(platform.geometry, poses, noise).factors
        return np.linalg.slogdet(np.einsum("kri,krj->ij", factors, factors))[1]

    assert not np.array_equal(paper.candidate_indices, tilted.candidate_indices)
    assert log_det(tilted.poses, angles) >= log_det(paper.poses, angles) - 1e-9
    assert log_det(paper.poses, NoiseModel()) >= log_det(tilted.poses, NoiseModel()) - 1e-9


def test_the_joint_plan_honours_continuous_certificate(platform):
    pool = make_candidates(platform, "random:40", seed=1)
    off = plan(platform, 10, candidates=pool, information="joint", continuous_certificate=False)
    on = plan(platform, 10, candidates=pool, information="joint")
    assert np.isnan(off.certificate.continuous_max_variance)
    assert np.isfinite(on.certificate.continuous_max_variance)
    np.testing.assert_array_equal(off.candidate_indices, on.candidate_indices)


def test_the_per_leg_plan_refuses_a_noise(platform):
    with pytest.raises(DesignError, match="per-leg plan"):
        plan(platform, 10, candidates="random:40", noise=NoiseModel(position_m=1e-4))


@pytest.mark.parametrize(("extra", "named"), [
    (["--position-noise", "1e-4"], "--position-noise"),
    (["--estimator", "gls", "--solver", "cvxpy"], "--solver"),
    (["--n-starts", "3"], "--n-starts"),
    (["--units", "mm"], "--units"),
    (["--stroke-margin", "0.05"], "--stroke-margin"),
    (["--estimator", "gls", "--information", "per-leg"], "--information"),
    (["--device", "points"], "--targets"),
    (["--targets-known"], "--targets-known"),
])
def test_plan_refuses_in_one_line_what_would_change_nothing(tmp_path, capsys, extra, named):
    out = tmp_path / "plan.json"
    assert main(["plan", "--urdf", str(GEOMETRY), "-n", "10", "--candidates", "random:40",
                 *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0]
    assert not out.exists()


def test_information_joint_is_estimator_gls(tmp_path):
    """The deprecated spelling gives the very same plan."""
    import json

    files = []
    for k, extra in enumerate((["--information", "joint"], ["--estimator", "gls"])):
        out = tmp_path / f"p{k}.json"
        assert main(["plan", "--urdf", str(GEOMETRY), "-n", "10", "--candidates", "random:40",
                     *extra, "--out", str(out)]) == 0
        files.append(json.loads(out.read_text()))
    assert files[0]["poses"] == files[1]["poses"]
    assert files[0]["certificate"]["exact_efficiency"] == \
        files[1]["certificate"]["exact_efficiency"]
