"""Which bodies and joints of a foreign model make the base, the platform and the six legs.

Pinocchio merges fixed joints into their parent body, so a body is a joint index (0: the
root link, the base).  Welds (``6d`` closures) merge two bodies into one rigid body (a CAD
export splits a link in two and welds the halves).  Moving joints and ball (``3d``) closures
are the edges between rigid bodies; a free-flyer joint constrains nothing and is no edge.  The
base is the root's body; the platform is the one other body where three or more chains meet
(or the one the closures file names).  Each leg is the chain of edges from the base to the
platform through bodies with exactly two edges.  Dead-end branches (a sensor, a dangling
visual joint) are pruned and reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import pinocchio as pin

from gough_pin.errors import UrdfConventionError
from gough_pin.kinematics.model_import.closed_chain import Closure, frame_id

REVOLUTE_KINDS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                  "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                  "JointModelRevoluteUnboundedUnaligned")
PRISMATIC_KINDS = ("JointModelPX", "JointModelPY", "JointModelPZ",
                   "JointModelPrismaticUnaligned")
BALL_KINDS = ("JointModelSpherical", "JointModelSphericalZYX")
FREE_KINDS = ("JointModelFreeFlyer",)


@dataclass(frozen=True)
class Edge:
    """One link between rigid bodies along a leg, walked from the base to the platform.

    ``kind``: ``revolute`` / ``prismatic`` / ``ball-joint`` (a joint, ``index`` its joint id)
    or ``ball-closure`` (``index`` the closure's position in the closures file).
    ``forward``: the joint's child body is on the platform side."""

    kind: str
    index: int
    forward: bool


@dataclass(frozen=True)
class Topology:
    """Base and platform bodies (representative joint ids), the legs as edge chains from the
    base, the joints outside every leg, and the welded groups."""

    base_body: int
    platform_body: int
    platform_joints: tuple[int, ...]
    legs: tuple[tuple[Edge, ...], ...]
    ignored_joints: tuple[str, ...]


class _Bodies:
    """Union-find of Pinocchio bodies (joint ids) merged by welds."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


def joint_kind(model: pin.Model, joint_id: int) -> str:
    """``revolute`` / ``prismatic`` / ``ball-joint`` / ``free`` for a joint, else an error."""
    short = model.joints[joint_id].shortname()
    for kinds, name in ((REVOLUTE_KINDS, "revolute"), (PRISMATIC_KINDS, "prismatic"),
                        (BALL_KINDS, "ball-joint"), (FREE_KINDS, "free")):
        if short in kinds:
            return name
    raise UrdfConventionError(
        f"joint '{model.names[joint_id]}' has type {short}: a Gough platform's joints are "
        "revolute, prismatic, spherical, fixed or (for a free platform) floating")


def analyse_topology(model: pin.Model, closures: tuple[Closure, ...], source: str,
                     platform_link: str | None = None) -> Topology:
    """Find base, platform and the six legs of ``model`` closed by ``closures``."""
    bodies = _Bodies(model.njoints)
    frame_body = {}
    for closure in closures:
        for name in (closure.frame_a, closure.frame_b):
            if not model.existFrame(name):
                raise UrdfConventionError(
                    f"{source}: closure frame '{name}' is not a link or frame of the URDF")
            frame_body[name] = model.frames[frame_id(model, name)].parentJoint
    for closure in closures:
        if closure.kind == "6d":
            bodies.union(frame_body[closure.frame_a], frame_body[closure.frame_b])
    edges: list[tuple[int, int, Edge]] = []  # (parent-side body, child-side body, edge)
    for joint_id in range(1, model.njoints):
        kind = joint_kind(model, joint_id)
        if kind == "free":
            continue
        parent, child = bodies.find(model.parents[joint_id]), bodies.find(joint_id)
        if parent == child:
            raise UrdfConventionError(
                f"{source}: joint '{model.names[joint_id]}' moves inside a welded body (a 6d "
                "closure welds both of its sides)")
        edges.append((parent, child, Edge(kind, joint_id, True)))
    for k, closure in enumerate(closures):
        if closure.kind != "3d":
            continue
        a, b = bodies.find(frame_body[closure.frame_a]), bodies.find(frame_body[closure.frame_b])
        if a == b:
            raise UrdfConventionError(
                f"{source}: ball closure [{closure.frame_a}, {closure.frame_b}] joins a body to "
                "itself")
        edges.append((a, b, Edge("ball-closure", k, True)))
    base = bodies.find(0)
    if platform_link is not None:
        if not model.existFrame(platform_link):
            raise UrdfConventionError(f"{source}: platform link '{platform_link}' is not in the "
                                      "URDF")
        platform = bodies.find(model.frames[frame_id(model, platform_link)].parentJoint)
    else:
        platform = -1
    ignored: list[str] = []
    # prune dead ends (degree-1 bodies other than base and platform), repeatedly
    while True:
        degree: dict[int, int] = {}
        for a, b, _ in edges:
            degree[a] = degree.get(a, 0) + 1
            degree[b] = degree.get(b, 0) + 1
        leaves = {n for n, d in degree.items() if d == 1 and n not in (base, platform)}
        if not leaves:
            break
        for _, _, edge in [e for e in edges if e[0] in leaves or e[1] in leaves]:
            ignored.append(model.names[edge.index] if edge.kind != "ball-closure"
                           else f"closure {edge.index + 1}")
        edges = [e for e in edges if e[0] not in leaves and e[1] not in leaves]
    if platform < 0:
        hubs = sorted(n for n, d in degree.items() if d >= 3 and n != base)
        if len(hubs) != 1:
            names = [_body_name(model, n) for n in hubs]
            raise UrdfConventionError(
                f"{source}: cannot tell the platform: {len(hubs)} bodies other than the base "
                f"join three or more chains ({names}); name it with 'platform: <link>' in the "
                "closures file")
        platform = hubs[0]
    legs = []
    for start in [e for e in edges if platform in (e[0], e[1])]:
        legs.append(_walk(model, edges, start, platform, base, source))
    if len(legs) != 6:
        raise UrdfConventionError(
            f"{source}: found {len(legs)} chains between the base and the platform "
            f"('{_body_name(model, platform)}'), a Gough platform has 6")
    members = tuple(j for j in range(model.njoints) if bodies.find(j) == platform)
    return Topology(base_body=base, platform_body=platform, platform_joints=members,
                    legs=tuple(legs), ignored_joints=tuple(ignored))


def _body_name(model: pin.Model, body: int) -> str:
    return "base" if body == 0 else model.names[body]


def _walk(model: pin.Model, edges: list[tuple[int, int, Edge]], start: tuple[int, int, Edge],
          platform: int, base: int, source: str) -> tuple[Edge, ...]:
    """The chain of edges from the platform along ``start`` to the base, returned base first."""
    chain: list[Edge] = []
    node, edge = platform, start
    while True:
        a, b, e = edge
        nxt = a if b == node else b
        # walking toward the base: the edge's child side is the side we come from
        chain.append(Edge(e.kind, e.index, forward=(b == node)))
        if nxt == base:
            return tuple(reversed(chain))
        if nxt == platform:
            raise UrdfConventionError(f"{source}: a chain leaves the platform and comes back "
                                      f"to it through '{_body_name(model, node)}'")
        others = [x for x in edges if nxt in (x[0], x[1]) and x[2] is not e]
        if len(others) != 1:
            raise UrdfConventionError(
                f"{source}: body '{_body_name(model, nxt)}' on a leg has {len(others) + 1} "
                "joints or closures; each body of a leg links exactly two (U-P-S legs)")
        node, edge = nxt, others[0]
