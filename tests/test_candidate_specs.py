"""The candidate-generator registry and its spec parser (issue 16 item 3)."""

from __future__ import annotations

import numpy as np
import pytest

from gough_pin.cli import build_parser
from gough_pin.design import candidate_specs
from gough_pin.design.candidate_pool import Candidates
from gough_pin.design.candidate_specs import (
    REGISTRY,
    CandidateGenerator,
    candidates_help,
    format_candidates_spec,
    parse_candidates_spec,
    register,
    unregister,
)
from gough_pin.design.planner import make_candidates, plan
from gough_pin.errors import DesignError


@pytest.mark.parametrize("spec", ["corners", "boundary", "vertices", "random:2000",
                                  "corners+random:10", "vertices+corners+boundary",
                                  "data/poses.csv", "random:5+runs/measured.CSV+corners"])
def test_specs_round_trip(spec):
    terms = parse_candidates_spec(spec)
    assert format_candidates_spec(terms) == spec
    assert parse_candidates_spec(format_candidates_spec(terms)) == terms
    assert len(terms) == spec.count("+") + 1
    for term, text in zip(terms, spec.split("+"), strict=True):
        assert term.is_file == text.lower().endswith(".csv")
        if not term.is_file:
            assert term.name == text.split(":")[0]
    assert parse_candidates_spec("random:2000")[0].argument == 2000


@pytest.mark.parametrize("spec,named", [
    ("bogus", "'bogus'"), ("corners+bogus:3", "'bogus'"), ("corner", "'corner'"),
    ("poses.txt", "'poses.txt'"), ("corners+", "empty"), ("random", "'random'"),
    ("random:x", "'random:x'"), ("random:0", "'random:0'"), ("random:", "'random:'"),
    ("corners:3", "'corners:3'"), ("vertices+random:-4", "'random:-4'")])
def test_bad_terms_are_refused_naming_the_token(spec, named):
    with pytest.raises(DesignError) as caught:
        parse_candidates_spec(spec)
    message = str(caught.value)
    assert named in message
    if "+" in spec:  # the whole spec is named too
        assert repr(spec) in message
    if "bogus" in spec or "corner" == spec:  # what exists is listed
        for generator in REGISTRY.values():
            assert generator.usage in message


def test_unknown_generator_refused_by_make_candidates(platform):
    with pytest.raises(DesignError, match="unknown candidate generator 'nope'"):
        make_candidates(platform, "corners+nope")


def test_registering_a_taken_or_malformed_name_is_refused():
    with pytest.raises(DesignError, match="registered already"):
        register(CandidateGenerator("corners", "again", lambda *a, **k: None))
    for name in ("a+b", "a:b", "x.csv", ""):
        with pytest.raises(DesignError):
            register(CandidateGenerator(name, "bad", lambda *a, **k: None))


def _plan_help() -> str:
    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return " ".join(subparsers.choices["plan"].format_help().split())


def _toy(platform, count, seed, stroke_margin):
    """Poses scattered about home, some infeasible (the planner drops those)."""
    geometry = platform.geometry
    rng = np.random.default_rng(seed)
    spread = np.array([0.15 * platform.length_scale_m] * 3 + [0.3] * 3)
    poses = geometry.home_pose + rng.uniform(-1, 1, size=(count, 6)) * spread
    return Candidates(poses, f"toy:{count} scattered about home")


@pytest.fixture()
def toy():
    generator = register(CandidateGenerator(
        "toy", "poses scattered about home (a test generator)", _toy, argument="K",
        parse_argument=int))
    yield generator
    unregister("toy")


def test_help_text_lists_every_registered_generator(toy):
    text, plan_help = candidates_help(), _plan_help()
    assert set(REGISTRY) >= {"corners", "boundary", "vertices", "random", "toy"}
    for generator in REGISTRY.values():
        assert generator.usage in text
        assert generator.help in text
        assert f"{generator.usage}: {generator.help}"[:40] in plan_help
    assert candidate_specs.FILE_TERM in plan_help


def test_a_registered_toy_generator_works_through_plan(platform, toy):
    made = make_candidates(platform, "toy:60", seed=3)
    expected = _toy(platform, 60, 3, 0.0).poses
    feasible = platform.is_feasible(expected)
    assert 0 < made.dropped_infeasible == int((~feasible).sum())
    assert np.allclose(made.poses, expected[feasible])
    result = plan(platform, 8, candidates="toy:60+corners", method="detmax", seed=3,
                  continuous_certificate=False)
    assert result.candidates.description.startswith("toy:60 scattered about home")
    union = np.vstack([expected[feasible], make_candidates(platform, "corners").poses])
    for pose in result.poses:  # every planned pose is one of the union's
        assert np.min(np.abs(union - pose).max(axis=1)) < 1e-12
    assert platform.is_feasible(result.poses).all()
