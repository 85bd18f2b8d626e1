r"""Poses drawn uniformly on a platform's feasible workspace, by seeded rejection sampling.

The sampler every layer uses: candidate pools for planning (:mod:`gough_pin.design.candidates`),
the workspace average of the predicted accuracy (:mod:`gough_pin.measurement.accuracy`), the
viewer's random poses.  It lives with the kinematics because it needs nothing but the platform's
feasibility test and its explored workspace (:mod:`gough_pin.kinematics.workspace`).
"""

from __future__ import annotations

import numpy as np

from gough_pin.errors import DesignError
from gough_pin.kinematics.platform import Platform
from gough_pin.pose import FloatArray
from gough_pin.progress import progress_bar

#: Poses per feasibility call in rejection sampling: a slice's temporaries stay in the CPU
#: caches (measured on the small instrument, 0.06 % acceptance: 0.4-0.5 us a pose in slices of
#: 8192, 2.3-2.8 us in one call of 200 000).  The draws themselves are unchanged.
FEASIBILITY_SLICE = 8192


def _feasible_in_slices(platform: Platform, poses: FloatArray) -> np.ndarray:
    """``platform.is_feasible(poses)``, evaluated :data:`FEASIBILITY_SLICE` poses at a time."""
    return np.concatenate([np.asarray(platform.is_feasible(poses[i:i + FEASIBILITY_SLICE]),
                                      dtype=bool).reshape(-1)
                           for i in range(0, poses.shape[0], FEASIBILITY_SLICE)]
                          or [np.zeros(0, dtype=bool)])


def sampling_box(platform: Platform) -> FloatArray:
    """Box ``(6, 2)`` that holds the feasible workspace, for rejection sampling: the explored
    extent widened by a margin (:func:`gough_pin.kinematics.workspace.explore_workspace`)."""
    return platform.workspace().box.copy()


def random_feasible_poses(
    platform: Platform,
    count: int,
    seed: int = 0,
    box: FloatArray | None = None,
    max_draws: int = 100_000_000,
) -> FloatArray:
    """``count`` poses ``(count, 6)`` uniform on the feasible workspace by seeded rejection
    sampling: in ``box (6, 2)`` if given, else in the workspace's principal parallelepiped
    (:class:`gough_pin.kinematics.workspace.Workspace`), which holds the workspace whatever the home
    pose."""
    if count < 0:
        raise DesignError(f"count of random poses must be >= 0, got {count}")
    cache = platform.__dict__.setdefault("_random_pose_cache", {})
    key = (int(count), int(seed), int(max_draws))
    if box is None and key in cache:  # seeded, so the same draw: keep it (accuracy, SQP)
        return cache[key].copy()
    rng = np.random.default_rng(seed)
    if box is None:
        workspace = platform.workspace()

        def draw(size: int) -> FloatArray:
            return workspace.draw(rng, size)
    else:
        box = np.asarray(box, dtype=float)

        def draw(size: int) -> FloatArray:
            return rng.uniform(box[:, 0], box[:, 1], size=(size, 6))
    accepted: list[FloatArray] = [np.zeros((0, 6))]
    total, drawn = 0, 0
    chunk = max(1000, 4 * count) if count < 20_000 else 50_000
    with progress_bar(count, "sampling poses", unit="pose", enabled=count >= 20_000) as bar:
        while total < count:
            if drawn >= max_draws:
                raise DesignError(
                    f"rejection sampling found only {total} of {count} feasible poses in "
                    f"{drawn} draws: the sampling region misses the workspace"
                )
            draws = draw(chunk)
            drawn += chunk
            keep = draws[_feasible_in_slices(platform, draws)]
            accepted.append(keep)
            total += keep.shape[0]
            bar.update(min(keep.shape[0], count - bar.n))
            # a workspace filling under 0.5 % of its sampling region (a small instrument whose
            # frames are far from its anchors): larger chunks, fewer Python round trips
            rate = total / drawn
            if rate < 5e-3:
                chunk = int(min(200_000, max(chunk, 1.2 * (count - total) / max(rate, 1e-4))))
    poses = np.concatenate(accepted)[:count]
    if box is None:
        cache[key] = poses.copy()
    return poses
