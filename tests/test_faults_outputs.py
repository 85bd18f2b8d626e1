"""Faults on outputs, concurrent runs, files and signals (issue 20).

Every case was reproduced against the code before the fix: side files of ``/dev/null`` landing
in ``/``, two concurrent runs mixing one output set, a FIFO's plan left in a temporary file,
255-byte names refused, owner and extended attributes lost, a link loop replaced, ``/dev/stdout``
refused, ``X.URDF`` renamed, ``view`` exiting 0 on Ctrl-C, start-up Ctrl-C tracebacks, multi-line
native errors, ``compare`` exiting 0 with every row failed.  Platforms come from
tests/geometries (not the bundled one).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from gough_pin.cli import main

CLI = [sys.executable, "-m", "gough_pin.cli"]
GEOMETRIES = Path(__file__).resolve().parent / "geometries"
FOREIGN = Path(__file__).resolve().parent / "foreign" / "cad_export"
TELESCOPE = GEOMETRIES / "telescope.yaml"
VERTICAL = GEOMETRIES / "vertical_horizontal.yaml"


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> dict[str, Path]:
    """A telescope platform URDF, a 12-pose plan and two simulated measurement files (two
    different simulated robots: seeds 0 and 5)."""
    folder = tmp_path_factory.mktemp("work")
    files = {"urdf": folder / "telescope.urdf", "plan": folder / "plan.json"}
    assert main(["urdf", "--geometry", str(TELESCOPE), "--out", str(files["urdf"])]) == 0
    assert main(["plan", "--urdf", str(files["urdf"]), "-n", "12", "--method", "random",
                 "--out", str(files["plan"])]) == 0
    for seed in (0, 5):
        files[f"m{seed}"] = folder / f"m{seed}.csv"
        assert main(["simulate", "--urdf", str(files["urdf"]), "--plan", str(files["plan"]),
                     "--trials", "2", "--seed", str(seed), "--out", str(folder / "r.json"),
                     "--measurements-out", str(files[f"m{seed}"])]) == 0
    return files


def _read_fifo(path: Path, sink: list[bytes]) -> threading.Thread:
    """A thread that reads ``path`` (a FIFO) to the end of every writer, until told to stop by
    a final empty write (the test opens and closes the FIFO once more)."""
    def run() -> None:
        while True:
            with path.open("rb") as handle:
                data = handle.read()
            if not data:
                return
            sink.append(data)
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def _stop_reader(path: Path, thread: threading.Thread) -> None:
    """Open and close the FIFO until the reader sees an empty write.  One open is not enough:
    an open that joins the last writer's session (the reader still draining its data) is not
    an empty write of its own, and the reader would then wait for a writer forever."""
    deadline = time.monotonic() + 30
    while thread.is_alive() and time.monotonic() < deadline:
        try:
            descriptor = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        except OSError:  # ENXIO: the reader is between two opens
            time.sleep(0.01)
            continue
        os.close(descriptor)
        thread.join(timeout=0.5)
    assert not thread.is_alive()


# ------------------------------------------------------ outputs land where they must not
ROOT_SIDE_FILES = [Path("/dev.urdf"), Path("/dev.yaml"), Path("/dev.report.json"),
                   Path("/dev.closures.yaml"), Path("/dev/null.closures.yaml"),
                   Path("/dev/null.truth.yaml"), Path("/dev/null.truth.device.yaml")]


def test_side_files_of_dev_null_go_into_it(work):
    before = {p for p in ROOT_SIDE_FILES if p.exists()}
    assert main(["calibrate", "--urdf", str(work["urdf"]), "--measurements", str(work["m0"]),
                 "--out", "/dev/null"]) == 0
    assert main(["urdf", "--geometry", str(TELESCOPE), "--out", "/dev/null"]) == 0
    assert main(["simulate", "--urdf", str(work["urdf"]), "--plan", str(work["plan"]),
                 "--trials", "2", "--out", "/dev/null", "--measurements-out", "/dev/null"]) == 0
    assert main(["simulate", "--urdf", str(work["urdf"]), "--plan", str(work["plan"]),
                 "--trials", "2", "--encoder-gains", "--device-frame", "unknown",
                 "--out", "/dev/null", "--measurements-out", "/dev/null"]) == 0
    assert {p for p in ROOT_SIDE_FILES if p.exists()} == before == set()
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_side_files_of_a_fifo_go_into_it_in_one_stream(work, tmp_path):
    fifo = tmp_path / "cal.urdf"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = _read_fifo(fifo, received)
    assert main(["calibrate", "--urdf", str(work["urdf"]), "--measurements", str(work["m0"]),
                 "--out", str(fifo)]) == 0
    _stop_reader(fifo, reader)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.urdf"]  # nothing beside it
    assert len(received) == 1  # one open: a `cat fifo` reader gets every file
    stream = received[0].decode()
    # the report, the calibrated geometry, the closures and the URDF, one after another
    report, end = json.JSONDecoder().raw_decode(stream)
    assert report["source"] == str(work["m0"])
    rest = stream[end:]
    assert "closed_loop:" in rest and "<robot" in rest and "base_anchors" in rest


def test_simulate_truth_of_a_fifo_measurement_goes_into_it(work, tmp_path):
    fifo = tmp_path / "m.csv"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = _read_fifo(fifo, received)
    assert main(["simulate", "--urdf", str(work["urdf"]), "--plan", str(work["plan"]),
                 "--trials", "2", "--out", str(tmp_path / "r.json"),
                 "--measurements-out", str(fifo)]) == 0
    _stop_reader(fifo, reader)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "r.json"]
    stream = b"".join(received).decode()
    assert "base_anchors" in stream and "L1" in stream  # true geometry, then the CSV


def test_import_refuses_to_overwrite_its_implied_closures_input(tmp_path, capsys):
    shutil.copytree(FOREIGN, tmp_path / "model")
    urdf = tmp_path / "model" / "hexapod.urdf"
    closures = tmp_path / "model" / "hexapod.closures.yaml"
    original = closures.read_bytes()
    assert main(["import", "--urdf", str(urdf), "--out", str(closures)]) == 2
    error = capsys.readouterr().err
    assert "same file as its closures file" in error and len(error.strip().splitlines()) == 1
    assert closures.read_bytes() == original
    # an explicit --closures elsewhere frees the default name
    other = tmp_path / "c.closures.yaml"
    other.write_bytes(original)
    assert main(["import", "--urdf", str(urdf), "--closures", str(other), "--out",
                 str(closures)]) == 0
    assert "base_anchors" in closures.read_text()


# ------------------------------------------------------------------------ concurrent runs
def _race(argvs: list[list[str]]) -> None:
    processes = [subprocess.Popen([*CLI, *argv], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for argv in argvs]
    for process in processes:
        _, error = process.communicate(timeout=300)
        assert process.returncode == 0, error


def test_two_concurrent_runs_leave_one_runs_complete_set(tmp_path):
    """25 races of two ``urdf`` runs (two files: URDF + closures) from different geometries
    on one output name: the pair must always be one run's pair.  (Without the group lock,
    5 of 25 such races mixed the pair on the 2-core test machine.)"""
    references = []
    for k, geometry in enumerate((TELESCOPE, VERTICAL)):
        out = tmp_path / f"ref{k}" / "same.urdf"
        assert main(["urdf", "--geometry", str(geometry), "--out", str(out)]) == 0
        references.append((out.read_text(), (out.parent / "same.closures.yaml").read_text()))
    assert references[0][0] != references[1][0] and references[0][1] != references[1][1]
    out = tmp_path / "race" / "same.urdf"
    out.parent.mkdir()
    seen = set()
    for _ in range(25):
        _race([["urdf", "--geometry", str(g), "--out", str(out)] for g in (TELESCOPE, VERTICAL)])
        pair = (out.read_text(), (out.parent / "same.closures.yaml").read_text())
        assert pair in references
        seen.add(references.index(pair))
        assert sorted(p.name for p in out.parent.iterdir()) == ["same.closures.yaml",
                                                                "same.urdf"]  # no temp left


@pytest.mark.slow
def test_concurrent_calibrations_leave_one_runs_complete_set(work, tmp_path):
    """A few races of two ``calibrate --out same.urdf`` from different measurements: URDF,
    closures, geometry YAML and report all come from one run."""
    out = tmp_path / "same.urdf"
    references = {}
    for name in ("m0", "m5"):
        ref = tmp_path / name / "same.urdf"
        assert main(["calibrate", "--urdf", str(work["urdf"]), "--measurements",
                     str(work[name]), "--out", str(ref)]) == 0
        references[str(work[name])] = {suffix: (ref.parent / f"same{suffix}").read_text()
                                       for suffix in (".urdf", ".closures.yaml", ".yaml")}
    for _ in range(4):
        _race([["calibrate", "--urdf", str(work["urdf"]), "--measurements", str(work[name]),
                "--out", str(out)] for name in ("m0", "m5")])
        source = json.loads((tmp_path / "same.report.json").read_text())["source"]
        for suffix, text in references[source].items():
            assert (tmp_path / f"same{suffix}").read_text() == text, suffix


def test_a_group_is_not_published_while_another_holds_the_directory(tmp_path):
    """The lock is real: while this test holds the directory's flock, a run stages its files
    but publishes none of them; released, it publishes both."""
    out = tmp_path / "held.urdf"
    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        process = subprocess.Popen([*CLI, "urdf", "--geometry", str(TELESCOPE), "--out",
                                    str(out)], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while len(list(tmp_path.glob(".gp-*.tmp"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        assert len(list(tmp_path.glob(".gp-*.tmp"))) == 2  # both staged ...
        assert process.poll() is None and not out.exists()  # ... none published
        assert not (tmp_path / "held.closures.yaml").exists()
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
    _, error = process.communicate(timeout=60)
    assert process.returncode == 0, error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["held.closures.yaml", "held.urdf"]


# ----------------------------------------------------------------------- files and signals
def test_ctrl_c_on_a_fifo_without_reader_leaves_no_temporary_file(work, tmp_path):
    fifo_dir, temp_dir = tmp_path / "out", tmp_path / "tmp"
    fifo_dir.mkdir()
    temp_dir.mkdir()
    fifo = fifo_dir / "plan.json"
    os.mkfifo(fifo)
    process = subprocess.Popen([*CLI, "plan", "--urdf", str(work["urdf"]), "-n", "8",
                                "--method", "random", "--out", str(fifo)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "TMPDIR": str(temp_dir)})
    deadline = time.monotonic() + 120
    # the plan is staged in the temporary folder, then the command blocks opening the FIFO
    while not any(p.stat().st_size for p in temp_dir.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    assert process.poll() is None
    process.send_signal(signal.SIGINT)
    _, error = process.communicate(timeout=60)
    assert process.returncode == 130, error
    assert error.strip().splitlines() == ["gough-pin plan: interrupted"]
    assert list(temp_dir.iterdir()) == []
    assert [p.name for p in fifo_dir.iterdir()] == ["plan.json"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_names_as_long_as_the_file_system_allows(tmp_path, capsys):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    for length in (limit - 5, limit):
        out = tmp_path / ("g" * (length - len(".yaml")) + ".yaml")
        assert len(out.name.encode()) == length
        assert main(["import", "--urdf", str(FOREIGN / "hexapod.urdf"), "--out",
                     str(out)]) == 0
        assert yaml.safe_load(out.read_text())["base_anchors"]
    # a URDF whose side file name is exactly at the limit
    urdf = tmp_path / ("u" * (limit - len(".closures.yaml")) + ".urdf")
    assert main(["urdf", "--geometry", str(TELESCOPE), "--out", str(urdf)]) == 0
    assert len((tmp_path / (urdf.stem + ".closures.yaml")).name.encode()) == limit
    capsys.readouterr()
    # one byte more is the file system's refusal, on one line, and nothing is left
    too_long = tmp_path / "x" / ("g" * (limit + 1 - len(".yaml")) + ".yaml")
    assert main(["import", "--urdf", str(FOREIGN / "hexapod.urdf"), "--out",
                 str(too_long)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "too long" in error[0].lower()
    assert list(too_long.parent.iterdir()) == []


def _xattrs_supported(path: Path) -> bool:
    try:
        os.setxattr(path, "user.gough_pin_probe", b"1")
        os.removexattr(path, "user.gough_pin_probe")
    except OSError as exc:
        if exc.errno in (errno.ENOTSUP, errno.EOPNOTSUPP, errno.EPERM):
            return False
        raise
    return True


def test_replaced_output_keeps_mode_and_extended_attributes(tmp_path):
    out = tmp_path / "kept.yaml"
    out.write_text("old\n")
    if not _xattrs_supported(out):
        pytest.skip("this file system has no user extended attributes")
    os.setxattr(out, "user.origin", b"lab-42")
    os.setxattr(out, "user.empty", b"")
    out.chmod(0o640)
    assert main(["import", "--urdf", str(FOREIGN / "hexapod.urdf"), "--out", str(out)]) == 0
    assert out.read_text() != "old\n"
    assert os.getxattr(out, "user.origin") == b"lab-42" and os.getxattr(out, "user.empty") == b""
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a file to another user needs root")
def test_replaced_output_keeps_its_owner_when_root(tmp_path):
    out = tmp_path / "owned.yaml"
    out.write_text("old\n")
    os.chown(out, 4242, 4343)
    out.chmod(0o4754)  # chown clears set-id bits: the mode must be set after the owner
    assert main(["import", "--urdf", str(FOREIGN / "hexapod.urdf"), "--out", str(out)]) == 0
    status = out.stat()
    assert (status.st_uid, status.st_gid) == (4242, 4343)
    assert stat.S_IMODE(status.st_mode) == 0o4754 and out.read_text() != "old\n"


def test_a_symlink_loop_is_a_clear_error_and_stays(tmp_path, capsys):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.symlink_to(b)
    b.symlink_to(a)
    assert main(["import", "--urdf", str(FOREIGN / "hexapod.urdf"), "--out", str(a)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "loop of symbolic links" in error[0] and str(a) in error[0]
    assert a.is_symlink() and b.is_symlink() and os.readlink(a) == str(b)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml", "b.yaml"]


def test_out_dev_stdout_into_a_pipe(tmp_path):
    reference = tmp_path / "stdout.urdf"  # same stem: the robot name and headers match
    assert main(["urdf", "--geometry", str(TELESCOPE), "--out", str(reference)]) == 0
    side, urdf = (tmp_path / "stdout.closures.yaml").read_text(), reference.read_text()
    done = subprocess.run([*CLI, "urdf", "--geometry", str(TELESCOPE), "--out", "/dev/stdout"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    # the side file, then the URDF, then the "wrote" line, all through the pipe
    start = done.stdout.index(urdf.splitlines()[0])
    assert yaml.safe_load(done.stdout[:start]) == yaml.safe_load(side)
    assert done.stdout[start:].startswith(urdf)
    assert done.stdout[start + len(urdf):].startswith("wrote /dev/stdout")
    # stdout redirected into a file (`>> log`): appended to, not replaced by a new file
    log = tmp_path / "log.txt"
    log.write_text("earlier line\n")
    inode = log.stat().st_ino
    with log.open("ab") as append:
        done = subprocess.run([*CLI, "urdf", "--geometry", str(TELESCOPE), "--out",
                               "/dev/stdout"], stdout=append, stderr=subprocess.PIPE,
                              text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    text = log.read_text()
    assert log.stat().st_ino == inode and text.startswith("earlier line\n")
    assert text[text.index(urdf.splitlines()[0]):].startswith(urdf)
    assert text.rstrip().endswith("wrote /dev/stdout and /dev/stdout")


def test_upper_case_suffixes_are_kept(work, tmp_path):
    out = tmp_path / "Cal.URDF"
    assert main(["calibrate", "--urdf", str(work["urdf"]), "--measurements", str(work["m0"]),
                 "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "Cal.URDF", "Cal.closures.yaml", "Cal.report.json", "Cal.yaml"]
    assert "<robot" in out.read_text()
    measured = tmp_path / "sim" / "M.CSV"
    assert main(["simulate", "--urdf", str(work["urdf"]), "--plan", str(work["plan"]),
                 "--trials", "2", "--out", str(tmp_path / "sim" / "R.JSON"),
                 "--measurements-out", str(measured)]) == 0
    assert sorted(p.name for p in measured.parent.iterdir()) == ["M.CSV", "M.truth.yaml",
                                                                 "R.JSON"]


def _servers_of(parent: int) -> list[int]:
    """PIDs of the meshcat servers started by process ``parent`` (their ``--parent``
    argument), so that other programs' viewers on this machine do not count."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            command = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"gough_pin.viewer.meshcat_server" in command and b"--parent" in command \
                and command[command.index(b"--parent") + 1] == str(parent).encode():
            found.append(int(entry.name))
    return found


def test_view_exits_130_on_ctrl_c(work):
    process = subprocess.Popen([*CLI, "view", "--urdf", str(work["urdf"]), "--plan",
                                str(work["plan"]), "--no-animate"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        for line in process.stdout:
            if "meshcat viewer at" in line:
                break
        assert len(_servers_of(process.pid)) == 1
        process.send_signal(signal.SIGINT)
        _, error = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, error
    assert error.strip().splitlines()[-1] == "gough-pin view: interrupted"
    assert "Traceback" not in error
    assert _servers_of(process.pid) == []  # the server stopped with the view


#: Modules that run before :mod:`gough_pin.entry` can install its SIGINT handler.
BEFORE_THE_GUARD = ("gough_pin/__init__.py", "gough_pin/errors.py", "gough_pin/__main__.py")


def test_ctrl_c_during_start_up_is_one_line_and_writes_nothing(tmp_path):
    """``python -m gough_pin`` runs what the ``gough-pin`` script runs (gough_pin.entry).
    Ctrl-C at 0.05 .. 0.4 s lands in the interpreter start, the imports or the command: each
    outcome is exit 130 with at most one line "interrupted" and nothing written (killed by
    the signal before Python installed its handler: -SIGINT, silent, which a shell also shows
    as 130), or a complete output when the command had already finished.  A Ctrl-C inside
    the interpreter's own site import, before gough_pin's first line, is Python's to report
    (``Fatal Python error: init_import_site``), as is one inside the few milliseconds of
    ``import gough_pin`` itself before the entry module runs (a short traceback); both write
    nothing."""
    outcomes = []
    for delay in (0.05, 0.1, 0.1, 0.15, 0.2, 0.3, 0.4):
        out = tmp_path / f"imported_{delay}_{len(outcomes)}.yaml"
        process = subprocess.Popen([sys.executable, "-m", "gough_pin", "import", "--urdf",
                                    str(FOREIGN / "hexapod.urdf"), "--out", str(out)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        process.send_signal(signal.SIGINT)
        _, error = process.communicate(timeout=120)
        if error.startswith("Fatal Python error: init_import_site"):
            # the interpreter's own start-up (site-packages, pip's editable-install finder),
            # before any gough_pin code can run: Python's message, and nothing written
            assert process.returncode != 0 and not out.exists()
            outcomes.append("interpreter")
            continue
        frames = [line.split('"')[1] for line in error.splitlines()
                  if line.strip().startswith('File "')]
        if frames and all(f.startswith("<frozen") or f.endswith(BEFORE_THE_GUARD)
                          for f in frames):
            # the ~4 ms of `import gough_pin` itself (runpy, __init__, errors) before the
            # entry module installs its handler: Python's traceback, and nothing written
            assert error.rstrip().endswith("KeyboardInterrupt") and not out.exists()
            outcomes.append("package import")
            continue
        assert "Traceback" not in error and "KeyboardInterrupt" not in error, error
        lines = error.strip().splitlines()
        if process.returncode == 0:
            assert yaml.safe_load(out.read_text())["base_anchors"]
            outcomes.append("finished")
            continue
        assert process.returncode in (130, -signal.SIGINT), error
        assert lines in ([], ["gough-pin: interrupted"], ["gough-pin import: interrupted"]), \
            error
        if lines:  # handled by gough-pin: nothing written
            assert not out.exists()
            outcomes.append("start-up" if lines == ["gough-pin: interrupted"] else "command")
        else:  # the signal's default action, before or after Python's own handler
            assert not out.exists() or yaml.safe_load(out.read_text())["base_anchors"]
            outcomes.append("silent")
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    assert "start-up" in outcomes, outcomes  # the guarded window was hit at least once


def test_the_package_imports_light_and_lazily():
    done = subprocess.run([sys.executable, "-c", (
        "import sys, gough_pin; light = 'pinocchio' not in sys.modules and 'numpy' not in "
        "sys.modules; from gough_pin import Platform, Geometry, reference_geometry; "
        "print(light, Platform.__name__, Geometry.__name__, reference_geometry.__name__)")],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "Platform", "Geometry", "reference_geometry"]


def test_native_urdf_errors_are_one_line(tmp_path):
    model = tmp_path / "model"
    shutil.copytree(FOREIGN, model)
    urdf = model / "hexapod.urdf"
    text = urdf.read_text()
    first_child = text.index("<child link=")
    urdf.write_text(text[:first_child] + text[text.index("/>", first_child) + 2:])
    done = subprocess.run([*CLI, "import", "--urdf", str(urdf), "--out",
                           str(tmp_path / "g.yaml")], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    # urdfdom's own diagnosis (printed on fd 2 by the C++ parser) is in the one line
    assert "missing a parent and/or child link" in lines[0] and "model.cpp" not in lines[0]


def test_native_mesh_errors_are_one_line(tmp_path):
    model = tmp_path / "model"
    shutil.copytree(FOREIGN, model)
    (model / "cad_hexapod" / "meshes" / "base_link.stl").write_text("not an STL\n")
    done = subprocess.run([*CLI, "view", "--urdf", str(model / "hexapod.urdf"), "--html",
                           str(tmp_path / "v.html")], capture_output=True, text=True,
                          timeout=300)
    lines = done.stderr.strip().splitlines()
    if done.returncode == 0:  # the viewer may draw an unreadable mesh as a box, with a warning
        assert all(line.startswith("warning:") for line in lines), done.stderr
    else:
        assert done.returncode == 2 and len(lines) == 1, done.stderr
        assert "base_link.stl" in lines[0] and "assimp.cpp" not in lines[0]


def test_native_call_folds_the_parsers_stderr_into_the_exception(capfd):
    import pinocchio as pin

    from gough_pin.kinematics.native import native_call

    bad = ('<robot name="r"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
           '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
           '</robot>')
    with pytest.raises((RuntimeError, ValueError)) as caught:
        native_call(pin.buildModelFromXML, bad)
    message = str(caught.value)
    assert "\n" not in message and "child link" in message
    assert capfd.readouterr().err == ""  # nothing leaked onto the terminal
    # a good model passes through, with its fd 2 restored afterwards
    good = '<robot name="r"><link name="a"/></robot>'
    assert native_call(pin.buildModelFromXML, good).nq == 0
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"


def test_compare_fails_when_every_method_failed(work, tmp_path, capsys):
    out = tmp_path / "cmp.json"
    assert main(["compare", "--urdf", str(work["urdf"]), "-n", "1", "--methods",
                 "random,detmax", "--trials", "2", "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "every method failed" in error[0] and "7 poses" in error[0]
    assert not out.exists()
    # one method that works is enough to write the comparison
    assert main(["compare", "--urdf", str(work["urdf"]), "-n", "7", "--methods",
                 "random", "--trials", "2", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["rows"]


def test_an_interrupt_inside_an_extension_import_is_an_interrupt(capsys):
    """A Ctrl-C that lands in a compiled extension's initialisation (scipy's HiGHS wrapper, in
    a subcommand's lazy import) surfaces as ``ImportError: initialization failed`` caused by
    the KeyboardInterrupt (seen in CI): one line and 130, like the KeyboardInterrupt itself;
    an ImportError of any other cause is not swallowed."""
    import argparse

    from gough_pin import cli

    def raising(cause):
        def handler(args):
            try:
                raise cause
            except BaseException as exc:
                raise ImportError("initialization failed") from exc
        return handler

    for cause, expected in ((KeyboardInterrupt(), 130), (OSError("no such file"), None)):
        parser = argparse.ArgumentParser(prog="gough-pin")
        parser.set_defaults(handler=raising(cause), command="import", debug=False)
        if expected is None:
            with pytest.raises(ImportError):
                cli.main([], parser=parser)
            continue
        assert cli.main([], parser=parser) == expected
        assert capsys.readouterr().err == "gough-pin import: interrupted\n"
