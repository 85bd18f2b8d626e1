r"""Candidate generators in one registry, and the one parser of ``--candidates`` specs.

A spec is one or more terms joined by ``+`` (their union, duplicates removed): the name of a
registered generator (``corners``), a generator with its argument (``random:2000``), or a
``.csv`` file of poses.  Each :class:`CandidateGenerator` says its name, its argument (if
any, with the function that checks it), one line of help and the function that makes the
candidates; :func:`candidates_help` builds the command line's help text from the registry,
so a generator registered with :func:`register` is planned with, parsed and documented with
no other change.

This module imports nothing heavy (the generators import their modules when called), so the
command line can build its help from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gough_pin.errors import DesignError

if TYPE_CHECKING:
    from gough_pin.design.candidate_pool import Candidates
    from gough_pin.kinematics.platform import Platform

#: The spec term that names a file of poses, for messages and help.
FILE_TERM = "poses.csv"
#: Joins the terms of a union.
UNION = "+"


@dataclass(frozen=True)
class CandidateGenerator:
    """A registered way of making candidates.

    Attributes:
        name: the term on the command line (``random`` in ``random:K``).
        help: one line for ``--help``.
        make: ``make(platform, argument, seed=..., stroke_margin=...)`` -> ``Candidates``
            (``argument`` is ``None`` for a generator without one).
        argument: the argument's placeholder (``"K"``), ``None`` when it takes none.
        parse_argument: turns the text after ``:`` into the argument; raises ``ValueError``
            saying what the argument needs (``"needs an integer K"``).
        feasible_by_construction: its poses are feasible already; otherwise the planner
            drops the infeasible ones (saying how many) as for a file of poses.
    """

    name: str
    help: str
    make: Callable[..., Candidates]
    argument: str | None = None
    parse_argument: Callable[[str], Any] | None = None
    feasible_by_construction: bool = False

    @property
    def usage(self) -> str:
        """How it is written in a spec: ``corners``, ``random:K``."""
        return self.name if self.argument is None else f"{self.name}:{self.argument}"


@dataclass(frozen=True)
class SpecTerm:
    """One term of a spec: a generator and its parsed argument, or a file of poses.

    Attributes:
        name: the generator's name, or ``None`` for a file.
        argument: the parsed argument (``None`` without one), or the file's path.
        text: the term as written (the round trip of :func:`format_candidates_spec`).
    """

    name: str | None
    argument: Any
    text: str

    @property
    def is_file(self) -> bool:
        return self.name is None

    @property
    def generator(self) -> CandidateGenerator:
        return REGISTRY[self.name] if self.name is not None else _no_generator(self.text)


def _no_generator(text: str) -> CandidateGenerator:
    raise DesignError(f"candidates term {text!r} is a file of poses, not a generator")


REGISTRY: dict[str, CandidateGenerator] = {}


def register(generator: CandidateGenerator) -> CandidateGenerator:
    """Add ``generator`` to the registry (a name taken already is refused)."""
    if not generator.name or any(c in generator.name for c in f"{UNION}: ") or \
            generator.name.lower().endswith(".csv"):
        raise DesignError(f"a candidate generator needs a name without '{UNION}', ':' or "
                          f"spaces that is not a .csv file; got {generator.name!r}")
    if generator.name in REGISTRY:
        raise DesignError(f"candidate generator {generator.name!r} is registered already")
    REGISTRY[generator.name] = generator
    return generator


def unregister(name: str) -> None:
    """Remove a registered generator (for tests and plug-ins that register temporarily)."""
    REGISTRY.pop(name, None)


def _choices() -> str:
    return ", ".join([g.usage for g in REGISTRY.values()] + [f"a {FILE_TERM.split('.')[-1]} "
                                                             "file of poses"])


def parse_term(text: str, spec: str | None = None) -> SpecTerm:
    """One term (``corners``, ``random:2000``, ``poses.csv``); :class:`DesignError` naming the
    bad token (and the whole spec it came from) if it is not one."""
    where = f" in --candidates {spec!r}" if spec is not None and spec != text else ""
    token = text.strip()
    if not token:
        raise DesignError(f"empty candidates term{where} (terms are joined by {UNION!r}): "
                          f"choose {_choices()}")
    if token.lower().endswith(".csv"):
        return SpecTerm(None, Path(token), token)
    name, colon, raw = token.partition(":")
    generator = REGISTRY.get(name)
    if generator is None:
        raise DesignError(f"unknown candidate generator {name!r}{where}: choose {_choices()}")
    if generator.argument is None:
        if colon:
            raise DesignError(f"candidates {name!r} takes no argument, got {token!r}{where}")
        return SpecTerm(name, None, token)
    if not colon or not raw:
        raise DesignError(f"candidates {generator.usage!r} needs its {generator.argument}, "
                          f"got {token!r}{where}")
    try:
        argument = generator.parse_argument(raw) if generator.parse_argument else raw
    except ValueError as exc:
        raise DesignError(f"candidates {generator.usage!r} {exc}, got {token!r}{where}"
                          ) from None
    return SpecTerm(name, argument, token)


def parse_candidates_spec(spec: str) -> tuple[SpecTerm, ...]:
    """The terms of a spec (``corners+random:2000``), each checked (:func:`parse_term`)."""
    text = str(spec)
    return tuple(parse_term(part, text) for part in text.split(UNION))


def format_candidates_spec(terms: tuple[SpecTerm, ...] | list[SpecTerm]) -> str:
    """The spec of parsed ``terms``: ``parse_candidates_spec(format_candidates_spec(t)) == t``."""
    return UNION.join(term.text for term in terms)


def candidates_help() -> str:
    """The ``--candidates`` help text, from the registry."""
    terms = "; ".join(f"{g.usage}: {g.help}" for g in REGISTRY.values())
    return (f"{' | '.join(g.usage for g in REGISTRY.values())} | {FILE_TERM}, or a union with "
            f"{UNION} (e.g. corners{UNION}random:2000). {terms}; {FILE_TERM}: poses to choose "
            "from (x,y,z,q1,q2,q3; measured rows with L1..L6 give the nominal poses of their "
            "readings); corners too few for N fall back to the vertices of the feasible set")


# --- the built-in generators ----------------------------------------------------------------

def _positive_integer(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ValueError("needs an integer K") from None
    if value < 1:
        raise ValueError("needs K >= 1")
    return value


def _corners(platform: Platform, argument: None, seed: int, stroke_margin: float
             ) -> Candidates:
    from gough_pin.design.candidate_pool import Candidates
    from gough_pin.design.candidates import corner_poses

    corners = corner_poses(platform, seed=seed, stroke_margin=stroke_margin)
    margin = f", {stroke_margin:.2%} stroke margin" if stroke_margin else ""
    return Candidates(corners.poses, f"corners ({corners.n_corners_feasible} of "
                      f"{corners.n_corners} feasible{margin})", corners.n_corners -
                      corners.n_corners_feasible, stroke_margin)


def _boundary(platform: Platform, argument: None, seed: int, stroke_margin: float
              ) -> Candidates:
    import numpy as np

    from gough_pin.design.candidate_pool import Candidates
    from gough_pin.design.candidates import corner_poses
    from gough_pin.design.continuous_certificate import edge_poses

    corners = corner_poses(platform, seed=seed, stroke_margin=stroke_margin)
    edges = edge_poses(platform, stroke_margin=stroke_margin)
    return Candidates(np.vstack([corners.poses, edges]), f"boundary ({corners.poses.shape[0]} "
                      f"corners + {edges.shape[0]} edge poses)", 0, stroke_margin)


def _vertices(platform: Platform, argument: None, seed: int, stroke_margin: float
              ) -> Candidates:
    from gough_pin.design.candidate_pool import Candidates
    from gough_pin.design.vertices import vertex_poses

    found = vertex_poses(platform, seed=seed, stroke_margin=stroke_margin)
    return Candidates(found.poses, f"vertices ({found.vertices.shape[0]} vertices + "
                      f"{found.edges.shape[0]} edge points of the feasible set)", 0,
                      stroke_margin)


def _random(platform: Platform, count: int, seed: int, stroke_margin: float) -> Candidates:
    from gough_pin.design.candidate_pool import Candidates
    from gough_pin.kinematics.workspace_sampling import random_feasible_poses

    return Candidates(random_feasible_poses(platform, count, seed=seed),
                      f"random:{count} (seed {seed})")


register(CandidateGenerator(
    "corners", "Daney's 64 stroke-end corners (every leg at L_min or L_max), solved by "
    "forward kinematics, feasible ones", _corners, feasible_by_construction=True))
register(CandidateGenerator(
    "boundary", "the corners plus poses along the edges between them (legs at stroke ends "
    "but one)", _boundary, feasible_by_construction=True))
register(CandidateGenerator(
    "vertices", "vertices and edge points of the real feasible set (six / five active "
    "constraints among reading bounds, pose limits and joint cones)", _vertices,
    feasible_by_construction=True))
register(CandidateGenerator(
    "random", "K uniform random feasible poses (seeded)", _random, argument="K",
    parse_argument=_positive_integer, feasible_by_construction=True))
