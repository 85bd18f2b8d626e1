"""Hostile model files, each made here by the test: a URDF whose visuals name the user's own
files, XML entity bombs and external entities, URDFs the kinematics cannot use, closures files
with huge lists, YAML alias bombs (run under a 2 GiB address-space limit, so a regression
fails instead of eating the machine), and the import's YAML round trip."""

from __future__ import annotations

import base64
import os
import re
import resource
import struct
import subprocess
import sys
import time
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from foreign_models import box_stl, disc_obj, leg_chain_model, write_model

import gough_pin
from gough_pin.cli import main
from gough_pin.errors import UrdfConventionError
from gough_pin.kinematics.geometry import Geometry, parameter_names
from gough_pin.kinematics.model_import import import_urdf
from gough_pin.kinematics.model_import.meshes import MissingMeshWarning, UnsafeMeshWarning

WORKTREE = Path(__file__).resolve().parent.parent
SECRET = "SECRET-7f3a9c-do-not-share"  # in files outside the model's folder
INSIDE_SECRET = "NOT-A-TEXTURE-51d2"  # a text file inside it, named as a texture / a mesh
LEGIT = ("LEGIT-OBJ-e41b", "LEGIT-PKG-STL-93aa", "LEGIT-TEXTURE-c07d")
#: Address-space limit of the subprocesses that read hostile files.
MEMORY_LIMIT_BYTES = 2 << 30


# ---------------------------------------------------------------------- hostile files
def png_bytes(text: str) -> bytes:
    """A valid 1x1 PNG carrying ``text`` in a tEXt chunk."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"tEXt", b"Comment\x00" + text.encode())
            + chunk(b"IDAT", zlib.compress(b"\x00\xff\x00\x00")) + chunk(b"IEND", b""))


def collada(comment: str, textures: list[str] = (), doctype: str = "") -> str:
    """A valid COLLADA triangle (Pinocchio and the browser load it), ``comment`` in its
    asset, ``textures`` named in its ``library_images``."""
    images = "".join(f'<image id="t{k}" name="t{k}"><init_from>{path}</init_from></image>'
                     for k, path in enumerate(textures))
    return f"""<?xml version="1.0" encoding="utf-8"?>{doctype}
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><contributor><comments>{comment}</comments></contributor>
    <unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_images>{images}</library_images>
  <library_geometries><geometry id="tri" name="tri"><mesh>
    <source id="tri-pos"><float_array id="tri-pos-array" count="9">0 0 0 0.05 0 0 0 0.05 0
      </float_array><technique_common><accessor source="#tri-pos-array" count="3" stride="3">
      <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/><p>0 1 2</p>
    </triangles></mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="n">
    <instance_geometry url="#tri"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


def secret_stl(name: str) -> str:
    return box_stl(np.array([0.02, 0.02, 0.02])).replace("solid box", f"solid {name}")


def add_visuals(urdf: Path, link: str, filenames: list[str]) -> None:
    """Give ``link`` of ``urdf`` one extra mesh visual per file name."""
    visuals = "".join(f'    <visual><geometry><mesh filename="{name}"/></geometry></visual>\n'
                      for name in filenames)
    text = urdf.read_text()
    anchor = f'<link name="{link}">\n'
    assert anchor in text
    urdf.write_text(text.replace(anchor, anchor + visuals, 1))


def data_uri_payloads(blob: bytes, depth: int = 0) -> list[bytes]:
    """Every base64 data-URI payload in ``blob``, decoded, and those nested inside them (the
    page's scene is msgpack in a data URI; a COLLADA texture is a data URI inside that)."""
    found = []
    for match in re.finditer(rb"data:[\w/+.-]*;base64,([A-Za-z0-9+/=]+)", blob):
        payload = base64.b64decode(match.group(1) + b"=" * (-len(match.group(1)) % 4))
        found.append(payload)
        if depth < 4:
            found += data_uri_payloads(payload, depth + 1)
    return found


@pytest.fixture
def hostile_model(tmp_path, monkeypatch):
    """The leg_chain model in ``tmp_path/model``, its plate link given a visual for every
    way of naming a file outside the model's folder, plus legit meshes (relative, package://,
    a textured COLLADA) carrying markers of their own."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.stl").write_text(secret_stl(SECRET))
    (outside / "secret.obj").write_text(f"# {SECRET}\n" + disc_obj(0.02, 0.01))
    (outside / "secret.dae").write_text(collada(SECRET))
    (outside / "secret.txt").write_text(SECRET + "\n")
    (outside / "secret.png").write_bytes(png_bytes(SECRET))
    urdf = write_model(leg_chain_model(), tmp_path / "model")
    model = urdf.parent
    meshes = model / "meshes"
    (meshes / "link.stl").symlink_to(outside / "secret.stl")  # a symlink out of the folder
    (model / "evil_pkg").symlink_to(outside, target_is_directory=True)
    (meshes / "notes.txt").write_text(INSIDE_SECRET + "\n")
    (meshes / "outside_texture.dae").write_text(
        collada("textured", ["../../outside/secret.png", str(outside / "secret.txt")]))
    (meshes / "text_texture.dae").write_text(collada("text texture", ["notes.txt"]))
    (meshes / "doctype.dae").write_text(collada(
        "dtd", ["../../outside/secret.png"],
        doctype=f'\n<!DOCTYPE COLLADA [<!ENTITY s SYSTEM "{(outside / "secret.txt").as_uri()}">]>'))
    # legit meshes: what must still be drawn
    (meshes / "legit.obj").write_text(f"# {LEGIT[0]}\n" + disc_obj(0.02, 0.01))
    (model / "hexa_description" / "meshes" / "legit.stl").write_text(secret_stl(LEGIT[1]))
    (meshes / "legit.png").write_bytes(png_bytes(LEGIT[2]))
    (meshes / "legit.dae").write_text(collada("legit", ["legit.png"]))
    hostile = [
        str(outside / "secret.stl"),                                 # absolute path
        (outside / "secret.obj").as_uri(),                           # file:// URI
        "../outside/secret.stl",                                     # ../ traversal
        "meshes/../../outside/secret.dae",
        "package://hexa_description/../../outside/secret.stl",     # climbs out of its package
        "package://outside/secret.stl",                              # a folder beside the model
        f"package://{tmp_path.name}/outside/secret.obj",            # an ancestor's name
        "package://../outside/secret.stl",
        "package://hexa_description/" + str(outside / "secret.stl"),
        "meshes/link.stl",                                           # symlink out
        "package://evil_pkg/secret.stl",                             # symlinked package folder
        "meshes/notes.txt",                                          # not a mesh format
        "meshes/outside_texture.dae",                                # textures outside
        "meshes/text_texture.dae",                                   # a text file as texture
        "meshes/doctype.dae",                                        # entities in a mesh
    ]
    legit = ["meshes/legit.obj", "package://hexa_description/meshes/legit.stl",
             "meshes/legit.dae", str(meshes / "legit.obj")]
    add_visuals(urdf, "plateau", hostile + legit)
    return urdf, hostile, legit


def test_a_model_file_cannot_copy_local_files_into_the_page(hostile_model, tmp_path, capsys):
    urdf, hostile, legit = hostile_model
    page = tmp_path / "view.html"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["view", "--urdf", str(urdf), "--html", str(page)]) == 0
    refused = [str(w.message) for w in caught if issubclass(w.category, MissingMeshWarning)]
    assert len(refused) == len(hostile), "\n".join(refused)  # one warning (and box) each
    for name, message in zip(hostile, refused):
        assert f"'{name}'" in message or Path(name).name in message, (name, message)
    assert sum(issubclass(w.category, UnsafeMeshWarning) for w in caught) >= 10
    blob = page.read_bytes()
    payloads = data_uri_payloads(blob)
    assert len(payloads) > 1
    for secret in (SECRET, INSIDE_SECRET):
        assert secret.encode() not in blob
        assert not [p for p in payloads if secret.encode() in p], secret
    for marker in LEGIT:  # the legit meshes and texture are in the page (so the search works)
        assert any(marker.encode() in p for p in payloads), marker


def test_the_viewer_draws_a_box_for_each_refused_mesh(hostile_model):
    from gough_pin.viewer.viz import PlatformViewer

    urdf, hostile, legit = hostile_model
    platform = gough_pin.load_platform(urdf)
    with pytest.warns(UnsafeMeshWarning), PlatformViewer(platform) as viewer:
        assert viewer.missing_meshes == hostile
        paths = [g.meshPath for g in viewer.visual_model.geometryObjects]
    drawn = {Path(p).name for p in paths if p.endswith((".stl", ".obj", ".dae"))}
    assert {"legit.obj", "legit.stl", "legit.dae"} <= drawn
    assert not [p for p in paths if "outside" in p or "secret" in p or "notes" in p]


def test_a_ros_package_beside_the_model_and_ros_package_path_are_package_folders(
        tmp_path, monkeypatch):
    """package:// still finds a real ROS package (package.xml) beside an ancestor and one on
    ROS_PACKAGE_PATH, and absolute paths into a ROS_PACKAGE_PATH folder (what xacro writes)."""
    from gough_pin.kinematics.model_import.meshes import locate_mesh

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    workspace = tmp_path / "ws" / "src"
    urdf_dir = workspace / "robot_description" / "urdf"
    urdf_dir.mkdir(parents=True)
    for package in ("robot_description", "robot_meshes", "plain_folder"):
        (workspace / package / "meshes").mkdir(parents=True, exist_ok=True)
        (workspace / package / "meshes" / "m.stl").write_text(secret_stl(package))
    (workspace / "robot_description" / "package.xml").write_text("<package/>")
    (workspace / "robot_meshes" / "package.xml").write_text("<package/>")
    own = locate_mesh("package://robot_description/meshes/m.stl", urdf_dir)
    beside = locate_mesh("package://robot_meshes/meshes/m.stl", urdf_dir)
    assert own.path == (workspace / "robot_description/meshes/m.stl").resolve()
    assert beside.path == (workspace / "robot_meshes/meshes/m.stl").resolve()
    plain = locate_mesh("package://plain_folder/meshes/m.stl", urdf_dir)
    absolute = locate_mesh(str(workspace / "plain_folder/meshes/m.stl"), urdf_dir)
    assert plain.path is None and absolute.path is None and absolute.unsafe
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(workspace))
    assert locate_mesh("package://plain_folder/meshes/m.stl", urdf_dir).path is not None
    assert locate_mesh(str(workspace / "plain_folder/meshes/m.stl"), urdf_dir).path is not None
    assert locate_mesh("package://plain_folder/../robot_meshes/meshes/m.stl",
                       urdf_dir).path is None  # still no climbing out of the package
    # the URDF's own folder named like the package, no package.xml: inside the folder, read
    assert locate_mesh("package://meshes/m.stl", workspace / "plain_folder" / "meshes"
                       ).path == (workspace / "plain_folder/meshes/m.stl").resolve()


# ---------------------------------------------------------------------- XML entities
LAUGHS = """<!DOCTYPE robot [
<!ENTITY a "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa">
<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
<!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">
<!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;">
]>
"""


def with_doctype(urdf: Path, doctype: str, entity: str) -> Path:
    """``urdf`` with ``doctype`` after its XML declaration and ``&entity;`` as robot name."""
    text = urdf.read_text()
    head, _, rest = text.partition("\n")
    assert head.startswith("<?xml")
    rest = re.sub(r'<robot name="[^"]*"', f'<robot name="&{entity};"', rest, count=1)
    urdf.write_text(head + "\n" + doctype + rest)
    return urdf


def run_cli(*args: str, limit: bool = True) -> tuple[subprocess.CompletedProcess, float]:
    """``gough-pin args`` in a subprocess (this worktree's code), under
    :data:`MEMORY_LIMIT_BYTES` of address space; also the seconds it took."""
    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))

    env = {**os.environ, "PYTHONPATH": str(WORKTREE)}
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "gough_pin.cli", *args], env=env,
                            capture_output=True, text=True, timeout=300,
                            preexec_fn=limited if limit else None)
    return result, time.monotonic() - start


def assert_one_line_refusal(result: subprocess.CompletedProcess, *words: str) -> str:
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr[-2000:]
    assert len(lines[0]) < 600, lines[0][:2000]
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("command", ["import", "summary", "view"])
def test_a_billion_laughs_urdf_is_refused_before_any_parser_expands_it(tmp_path, command):
    urdf = with_doctype(write_model(leg_chain_model(), tmp_path / "m"), LAUGHS, "e")
    args = {"import": ["import", "--urdf", str(urdf), "--out", str(tmp_path / "g.yaml")],
            "summary": ["summary", "--urdf", str(urdf)],
            "view": ["view", "--urdf", str(urdf), "--html", str(tmp_path / "v.html")]}[command]
    result, _ = run_cli(*args)
    assert_one_line_refusal(result, str(urdf), "DOCTYPE")
    assert not (tmp_path / "g.yaml").exists() and not (tmp_path / "v.html").exists()


def test_external_entities_are_refused_in_both_urdf_conventions(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text(SECRET)
    doctype = f'<!DOCTYPE robot [<!ENTITY x SYSTEM "{secret.as_uri()}">]>\n'
    foreign = with_doctype(write_model(leg_chain_model(), tmp_path / "f"), doctype, "x")
    ours = tmp_path / "o" / "gough.urdf"
    assert main(["urdf", "--geometry", str(gough_pin.BUNDLED_DIR / "gough.yaml"),
                 "--out", str(ours)]) == 0
    ours = with_doctype(ours, doctype, "x")
    for urdf in (foreign, ours):
        with pytest.raises(UrdfConventionError, match=r"declares a DOCTYPE") as refused:
            gough_pin.load_platform(urdf)
        assert SECRET not in str(refused.value) and "\n" not in str(refused.value)
    with pytest.raises(UrdfConventionError, match=r"declares a DOCTYPE"):
        import_urdf(foreign)
    with pytest.raises(UrdfConventionError, match=r"declares a DOCTYPE"):
        gough_pin.Platform.from_urdf(ours)


# ---------------------------------------------------------------------- unusable URDFs
def edited_model(tmp_path: Path, old: str, new: str) -> Path:
    urdf = write_model(leg_chain_model(), tmp_path / "m")
    text = urdf.read_text()
    assert old in text
    urdf.write_text(text.replace(old, new, 1))
    return urdf


def test_a_zero_joint_axis_is_a_one_line_error_naming_the_joint(tmp_path, capsys):
    text = leg_chain_model().urdf_text
    joint, axis = re.search(r'<joint name="(\w+)" type="revolute">.*?(<axis xyz="[^"]*"/>)',
                            text, re.S).groups()
    urdf = edited_model(tmp_path, axis, '<axis xyz="0 0 0"/>')
    assert main(["import", "--urdf", str(urdf), "--out", str(tmp_path / "g.yaml")]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error and f"joint '{joint}'" in error and "zero axis" in error
    nan = edited_model(tmp_path / "n", axis, '<axis xyz="nan 0 1"/>')
    with pytest.raises(UrdfConventionError, match=rf"joint '{joint}'.*three finite numbers"):
        import_urdf(nan)


def test_a_prismatic_joint_with_lower_above_upper_is_refused(tmp_path, capsys):
    text = leg_chain_model().urdf_text
    block = re.search(r'<joint name="pied3_verin" type="prismatic">.*?</joint>', text, re.S)[0]
    lower, upper = re.search(r'lower="([^"]*)" upper="([^"]*)"', block).groups()
    assert float(lower) < float(upper)
    swapped = block.replace(f'lower="{lower}" upper="{upper}"',
                            f'lower="{upper}" upper="{lower}"')
    urdf = edited_model(tmp_path, block, swapped)
    assert main(["import", "--urdf", str(urdf), "--out", str(tmp_path / "g.yaml")]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error and "joint 'pied3_verin'" in error and "lower" in error
    assert main(["summary", "--urdf", str(urdf)]) == 2
    assert "pied3_verin" in capsys.readouterr().err


def huge_closures(tmp_path: Path, edit) -> tuple[Path, Path]:
    urdf = write_model(leg_chain_model(), tmp_path / "m")
    side = urdf.with_name("hexapod.closures.yaml")
    data = edit(yaml.safe_load(side.read_text()))
    side.write_text(yaml.dump(data, Dumper=_NoAliases, default_flow_style=True, width=200))
    return urdf, side


class _NoAliases(yaml.SafeDumper):
    def ignore_aliases(self, data: object) -> bool:
        return True


@pytest.mark.parametrize("key", ["closed_loop", "name_mot", "type", "home_pose",
                                 "parameter_std_m"])
def test_a_closures_file_with_a_huge_list_is_a_short_one_line_error(tmp_path, key, capsys):
    def edit(data: dict) -> dict:
        if key == "closed_loop":
            return {**data, key: data[key] * 3000}
        if key == "name_mot":
            return {**data, key: data[key] * 10000}
        if key == "type":
            return {**data, key: ["3d"] * 50000}
        return {**data, key: [0.001] * 50000}

    urdf, side = huge_closures(tmp_path, edit)
    assert main(["import", "--urdf", str(urdf), "--out", str(tmp_path / "g.yaml")]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error and len(error) < 400 and key in error, error[:1000]


def test_a_yaml_file_over_the_size_limit_is_refused(tmp_path, capsys):
    from gough_pin.io.fileio import MAX_YAML_CHARS

    urdf, side = huge_closures(tmp_path, lambda d: d)
    side.write_text(side.read_text() + "# " + "x" * MAX_YAML_CHARS + "\n")
    assert main(["import", "--urdf", str(urdf), "--out", str(tmp_path / "g.yaml")]) == 2
    assert "more than" in capsys.readouterr().err


# ---------------------------------------------------------------------- YAML alias bombs
def alias_bomb(levels: int = 9) -> str:
    """A flow sequence of nested aliases, 9 ** levels strings once expanded (~540 bytes)."""
    parts = ['&a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    parts += [f"&a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, levels)]
    return "[" + ", ".join(parts) + "]"


def test_the_alias_bomb_is_small_and_really_explodes():
    from gough_pin.io.fileio import MAX_ALIAS_EXPANSION

    text = alias_bomb()
    assert len(text) < 600
    value = yaml.safe_load(text)  # PyYAML shares the aliased lists: cheap to build ...
    count, stack = 0, [value]
    while stack and count <= 10 * MAX_ALIAS_EXPANSION:  # ... but not to walk
        item = stack.pop()
        count += 1
        if isinstance(item, list):
            stack.extend(item)
    assert count > 10 * MAX_ALIAS_EXPANSION


@pytest.mark.parametrize("field", ["name_mot", "platform", "type", "joint_limits_deg",
                                   "pose_limits"])
def test_an_alias_bomb_in_a_closures_field_is_refused_quickly(tmp_path, field):
    urdf = write_model(leg_chain_model(), tmp_path / "m")
    side = urdf.with_name("hexapod.closures.yaml")
    lines = [line for line in side.read_text().splitlines()
             if not line.startswith(f"{field}:")]
    bomb = alias_bomb()
    value = {"joint_limits_deg": f"{{base: {bomb}, platform: 30}}",
             "pose_limits": f"{{x: {bomb}}}"}.get(field, bomb)
    side.write_text("\n".join(lines + [f"{field}: {value}"]) + "\n")
    result, seconds = run_cli("import", "--urdf", str(urdf), "--out", str(tmp_path / "g.yaml"))
    assert_one_line_refusal(result, "hexapod.closures.yaml", "alias")
    assert seconds < 60, seconds  # the old code spent > 20 s and then ran out of memory
    assert not (tmp_path / "g.yaml").exists()


def test_an_alias_bomb_in_a_targets_file_is_refused_quickly(tmp_path):
    targets = tmp_path / "targets.yaml"
    targets.write_text(f"targets: {alias_bomb()}\n")
    result, seconds = run_cli("view", "--targets", str(targets), "--html",
                              str(tmp_path / "v.html"))
    assert_one_line_refusal(result, "targets.yaml", "alias")
    assert seconds < 60, seconds


def test_an_alias_bomb_in_a_device_file_is_refused_quickly(tmp_path):
    urdf = tmp_path / "cal.urdf"
    assert main(["urdf", "--geometry", str(gough_pin.BUNDLED_DIR / "gough.yaml"),
                 "--out", str(urdf)]) == 0
    g = Geometry.from_yaml(gough_pin.BUNDLED_DIR / "gough.yaml")
    readings = tmp_path / "readings.csv"
    middle = float(np.mean(g.reading_range))
    readings.write_text(",".join(f"L{k}" for k in range(1, 7)) + "\n"
                        + ",".join([repr(middle)] * 6) + "\n")
    device = tmp_path / "cal.device.yaml"
    device.write_text(f"device: pose\nencoder_gains: {alias_bomb()}\n")
    result, seconds = run_cli("predict", "--model", str(urdf), "--readings", str(readings),
                              "--out", str(tmp_path / "p.csv"))
    assert_one_line_refusal(result, "cal.device.yaml", "alias")
    assert seconds < 60, seconds


@pytest.mark.parametrize("text", [
    "a: &x [1, 2]\nb: [*x, *x]\n",                          # a small alias: read as before
    "base: &b {x: 1}\nother: {<<: *b, y: 2}\n",              # a merge key
])
def test_small_aliases_still_read(text):
    from gough_pin.io.fileio import load_yaml_text

    assert load_yaml_text(text) == yaml.safe_load(text)


@pytest.mark.parametrize("text", [
    "a: &x [*x]\n",                                          # recursive
    "a: &a {k1: 1, k2: 2, k3: 3, k4: 4, k5: 5, k6: 6, k7: 7, k8: 8, k9: 9}\n"
    + "".join(f"{n}: &{n} {{<<: [{', '.join([f'*{p}'] * 9)}]}}\n"
              for p, n in zip("abcdefg", "bcdefgh")),        # a merge-key bomb
])
def test_recursive_and_merge_key_bombs_are_refused(text):
    from gough_pin.io.fileio import YamlRefusedError, load_yaml_text

    with pytest.raises(YamlRefusedError):
        load_yaml_text(text)


def test_every_yaml_reader_refuses_the_bomb(tmp_path):
    """Geometry files and gough_pin's own URDF side files read through the same loader."""
    from gough_pin.errors import GeometryError

    geometry = tmp_path / "g.yaml"
    text = (gough_pin.BUNDLED_DIR / "gough.yaml").read_text()
    geometry.write_text(text + f"pose_limits: {{x: {alias_bomb()}}}\n")
    with pytest.raises(GeometryError, match=r"g\.yaml: its aliases"):
        Geometry.from_yaml(geometry)
    urdf = tmp_path / "o.urdf"
    assert main(["urdf", "--geometry", str(gough_pin.BUNDLED_DIR / "gough.yaml"),
                 "--out", str(urdf)]) == 0
    side = tmp_path / "o.closures.yaml"
    side.write_text(side.read_text() + f"parameter_std_m: {alias_bomb()}\n")
    with pytest.raises(UrdfConventionError, match=r"o\.closures\.yaml: its aliases"):
        gough_pin.load_platform(urdf)


def test_error_messages_echo_a_bounded_value():
    from gough_pin.errors import SHOWN_LENGTH, shown

    value = yaml.safe_load(alias_bomb())
    assert len(shown(value)) <= SHOWN_LENGTH
    assert len(shown("x" * 10**6)) <= SHOWN_LENGTH
    assert shown([0.25, 1]) == "[0.25, 1]"  # short values unchanged
    assert "\n" not in shown(np.zeros((4, 4)))


# ---------------------------------------------------------------------- import round trip
@pytest.mark.parametrize("std", ["scalar", "42-list"])
def test_import_writes_readable_yaml_with_every_optional_key(tmp_path, std):
    urdf = write_model(leg_chain_model(), tmp_path / "m")
    side = urdf.with_name("hexapod.closures.yaml")
    rng = np.random.default_rng(3)
    std_value = 3e-4 if std == "scalar" else rng.uniform(1e-5, 1e-3, 42).tolist()
    limits = {"x": [-0.05, 0.04], "q3": [-0.2, float("inf")]}
    data = yaml.safe_load(side.read_text())
    side.write_text(yaml.safe_dump({**data, "parameter_std_m": std_value,
                                    "pose_limits": limits}, sort_keys=False))
    out = tmp_path / "imported.yaml"
    assert main(["import", "--urdf", str(urdf), "--out", str(out)]) == 0
    read = Geometry.from_yaml(out)  # valid YAML, a valid geometry
    expected_std = np.broadcast_to(np.asarray(std_value, dtype=float), (42,))
    np.testing.assert_array_equal(read.parameter_std_m, expected_std)
    for name, (lo, hi) in limits.items():
        index = ["x", "y", "z", "q1", "q2", "q3"].index(name)
        assert read.pose_limits[index].tolist() == [lo, hi]
    assert np.isinf(read.pose_limits[[1, 2, 3, 4]]).all()
    imported = import_urdf(urdf).geometry
    for key in ("base_anchors", "platform_anchors", "leg_offsets", "reading_range",
                "home_pose", "joint_limits_rad"):
        np.testing.assert_array_equal(getattr(read, key), getattr(imported, key), err_msg=key)
    assert len(parameter_names()) == 42
