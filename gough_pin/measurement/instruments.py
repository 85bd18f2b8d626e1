r"""The instrument registry: one line per measuring instrument, ``kind -> class``.

Each instrument implements the protocol of :mod:`gough_pin.measurement.devices` (its rows and
their units, its base-side and platform-side unknowns with their prior and gauge motions, its
files and its command-line refusals) in its own module; adding one is a line in
:func:`device_kinds`.  :data:`DEVICE_KINDS` holds the names (the ``--device`` choices).
"""

from __future__ import annotations

import os

from gough_pin.errors import MeasurementError
from gough_pin.io.fileio import read_yaml
from gough_pin.measurement.ballbar import BallbarDevice
from gough_pin.measurement.devices import Device, PointsDevice, PoseDevice


def device_kinds() -> dict[str, type]:
    """The instrument registry, ``kind -> class`` (:data:`DEVICE_KINDS` holds the names)."""
    # one line per instrument: its kind and its class (the protocol in measurement/devices.py)
    return {"pose": PoseDevice, "points": PointsDevice, "ballbar": BallbarDevice}


#: The instruments' names (``--device`` choices), in registry order.
DEVICE_KINDS: tuple[str, ...] = tuple(device_kinds())


def read_device(path: str | os.PathLike[str]) -> Device:
    """Read a device file written by :func:`write_device`; a tampered frame (not a rigid
    transform, strings, ragged rows) or targets are refused with the file and key."""
    where = f"device file {path}"
    data = read_yaml(path, "device", MeasurementError)
    kinds = device_kinds()
    if not isinstance(data, dict) or data.get("device") not in kinds:
        raise MeasurementError(f"{where}: 'device' must be one of {tuple(kinds)}")
    return kinds[data["device"]].from_dict(data, where)


def read_instrument_file(path: str | os.PathLike[str]) -> Device:
    """The instrument of a ``--targets`` file: a device file (``device: <kind>``, read through
    the registry by :func:`read_device`) or a bare targets file (``targets: [[x, y, z], ...]``,
    platform frame: tracker targets, :class:`PointsDevice`); anything else is refused with
    the file and what it lacks."""
    from gough_pin.measurement.devices import read_targets

    data = read_yaml(path, "instrument", MeasurementError)
    if isinstance(data, dict) and "device" not in data and "targets" in data:
        return PointsDevice(read_targets(path))
    if not isinstance(data, dict) or "device" not in data:
        raise MeasurementError(
            f"instrument file {path}: expected 'device: <kind>' with kind one of "
            f"{DEVICE_KINDS} (e.g. device: ballbar, platform_ball: [x, y, z], stations: "
            "[[x, y, z], ...]) or a targets file (targets: [[x, y, z], ...], platform frame, "
            "m)")
    return read_device(path)
