"""The scene JSON Schema (docs/scene.schema.json) against the scenes of the repository and the CLI.

Every scene file in a `scenes` folder (examples, test fixtures) and every JSON example of
docs/scene-format.md validates; documents the reader refuses are refused by the schema too,
except for the two rules a schema cannot state (the first key names the kind, no key repeats),
which the CLI alone refuses.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator

ROOT = Path(__file__).resolve().parents[3]
SCHEMA = json.loads((ROOT / "docs" / "scene.schema.json").read_text())
SPEC = (ROOT / "docs" / "scene-format.md").read_text()

#: Folders never searched for scenes (build outputs, environments).
SKIPPED = {"target", ".venv", "node_modules", ".git"}


def validator() -> Draft202012Validator:
    """A validator of the scene schema, itself checked against the draft's metaschema."""
    Draft202012Validator.check_schema(SCHEMA)
    return Draft202012Validator(SCHEMA)


def scene_files() -> list[Path]:
    """Every `*.json` file in a folder named `scenes` in the repository."""
    found = []
    for path in ROOT.rglob("scenes/*.json"):
        if not SKIPPED.intersection(path.relative_to(ROOT).parts):
            found.append(path)
    return sorted(found)


def spec_examples() -> list[str]:
    """The ```json blocks of the specification."""
    return re.findall(r"^```json\n(.*?)^```$", SPEC, flags=re.S | re.M)


def dexmorph_binary() -> Path:
    """The CLI: `DEXMORPH_BIN`, else the debug build, else the release build."""
    given = os.environ.get("DEXMORPH_BIN")
    candidates = [Path(given)] if given else []
    candidates += [ROOT / "target" / "debug" / "dexmorph", ROOT / "target" / "release" / "dexmorph"]
    for path in candidates:
        if path.is_file():
            return path
    pytest.skip("no dexmorph binary built (cargo build -p dexmorph-cli, or set DEXMORPH_BIN)")


def test_the_repository_holds_scenes_to_check() -> None:
    """The examples and the integration tests hold scenes, the specification examples."""
    names = {p.relative_to(ROOT).parts[0] for p in scene_files()}
    assert {"examples", "crates"} <= names, names
    assert len(spec_examples()) >= 8


@pytest.mark.parametrize("path", scene_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_scene_file_validates(path: Path) -> None:
    """A scene file of the repository is valid under the schema."""
    errors = [e.message for e in validator().iter_errors(json.loads(path.read_text()))]
    assert not errors, errors


@pytest.mark.parametrize("text", spec_examples(), ids=lambda t: t.split("\n")[0][:40])
def test_every_example_of_the_specification_validates(text: str) -> None:
    """An example of docs/scene-format.md is valid under the schema."""
    errors = [e.message for e in validator().iter_errors(json.loads(text))]
    assert not errors, errors


#: Documents both the schema and the reader refuse, with the node path the CLI names.
INVALID = [
    ('{"union": []}', "/union: "),
    ('{"union": [{"mesh": "cube.obj"}], "colour": "red"}', "/union: unknown key 'colour'"),
    ('{"union": [{"mesh": "cube.obj"}, {"cube": 1}]}', "/union/1: unknown kind 'cube'"),
    (
        '{"difference": [{"mesh": "cube.obj"}, {"transform": {"mesh": "cube.obj"}, '
        '"rotate": [0, 30]}]}',
        "/difference/1/transform: rotate needs 3 numbers",
    ),
    ('{"transform": {"mesh": "cube.obj"}}', "/transform: transform needs scale"),
    (
        '{"transform": {"mesh": "cube.obj"}, "matrix": [[1, 0, 0, 0], [0, 1, 0, 0], '
        '[0, 0, 1, 0], [0, 0, 0, 1]], "translate": [1, 0, 0]}',
        "/transform: matrix stands alone",
    ),
    (
        '{"transform": {"mesh": "cube.obj"}, "matrix": [[1, 0, 0, 0], [0, 1, 0, 0], '
        "[0, 0, 1, 0], [0, 0, 1, 1]]}",
        "/transform: ",
    ),
    ('{"transform": {"mesh": "cube.obj"}, "scale": 0}', "/transform: "),
    ('{"dilate": {"mesh": "cube.obj"}}', "/dilate: radius is required"),
    ('{"dilate": {"mesh": "cube.obj"}, "radius": -1}', "/dilate: "),
    ('{"erode": {"mesh": "cube.obj"}, "radius": 1, "shape": "sphere"}', "/erode: unknown shape"),
    (
        '{"open": {"mesh": "cube.obj"}, "radius": 1, "shape": "cube", "tolerance": 0.1}',
        "/open: tolerance applies to the ball only",
    ),
    (
        '{"close": {"mesh": "cube.obj"}, "radius": 1, "shape": "g:1,0,0", "fit": "inside"}',
        "/close: fit does not apply to a tool",
    ),
    ('{"close": {"mesh": "cube.obj"}, "radius": 1, "fit": "loose"}', "/close: unknown fit"),
    ('{"shell": {"mesh": "cube.obj"}, "thickness": 0}', "/shell: "),
    ('{"sheet": {"mesh": "cube.obj"}, "radius": 1}', "/sheet: unknown key 'radius'"),
    ('{"complement": {"mesh": "cube.obj"}}', "/complement: box is required"),
    ('{"complement": {"mesh": "cube.obj"}, "box": [[0, 0], [1, 1]]}', "/complement: box needs"),
    ('{"mesh": ""}', "/mesh: mesh needs a file path"),
    ('{"grid": 3}', "/grid: grid needs a file path"),
    ('{"union": [{"implicit": "x^2 - 1"}]}', "/union/0/implicit: box is required"),
    ('{"implicit": 3, "box": [[0, 0, 0], [1, 1, 1]]}', "/implicit: implicit needs an expression"),
    ('{"gyroid": 5}', "/gyroid: box is required: a gyroid needs a box"),
    ('{"schwarz-d": 5, "box": [[0, 0, 0], [1, 1, 1]], "rotate": [0, 1]}', "/schwarz-d: rotate"),
    ('{"sphere": 1, "radius": 2}', "/sphere: unknown key 'radius' (sphere takes center)"),
    ('{"cylinder": 1, "base": [0, 0, 0]}', "/cylinder: top is required"),
    ('{"torus": 3}', "/torus: minor is required"),
    ('{"rounded-box": [[0, 0, 0], [1, 1, 1]]}', "/rounded-box: radius is required"),
    ('{"voxels": "a.npy", "threshold": 1, "label": 2}', "/voxels: threshold and label exclude"),
    ('{"voxels": "a.nrrd", "mode": "smooth"}', "/voxels: mode must be"),
    ('{"voxels": ""}', "/voxels: voxels needs a file path"),
    ("[]", "/: a node is a JSON object"),
    ("{}", "/: an empty object is no node"),
]

#: Documents the reader refuses and a schema cannot: the first key names the kind, no key
#: repeats (the JSON parser under the validator keeps the last of two).
BEYOND_THE_SCHEMA = [
    ('{"radius": 1, "dilate": {"mesh": "cube.obj"}}', "/: the first key 'radius' is no kind"),
    (
        '{"dilate": {"mesh": "cube.obj"}, "radius": 1, "radius": 2}',
        "/dilate: the key 'radius' appears twice",
    ),
]

CUBE_OBJ = (
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\n"
    "f 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n"
)


def cli_error(text: str, folder: Path) -> str:
    """`dexmorph info` on the document: its one-line error (and exit status 2)."""
    (folder / "cube.obj").write_text(CUBE_OBJ)
    scene = folder / "scene.json"
    scene.write_text(text)
    run = subprocess.run(
        [str(dexmorph_binary()), "info", str(scene)], capture_output=True, text=True, check=False
    )
    assert run.returncode == 2, (text, run.stdout, run.stderr)
    assert run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith(f"dexmorph: error: {scene}: "), lines[0]
    return lines[0]


@pytest.mark.parametrize(("text", "needle"), INVALID, ids=[t[:40] for t, _ in INVALID])
def test_invalid_documents_are_refused_by_the_schema_and_the_cli(
    text: str, needle: str, tmp_path: Path
) -> None:
    """The schema refuses the document, and the CLI names the node in one line."""
    assert not validator().is_valid(json.loads(text)), text
    line = cli_error(text, tmp_path)
    assert needle in line, line


@pytest.mark.parametrize(("text", "needle"), BEYOND_THE_SCHEMA, ids=["first key", "repeated"])
def test_what_a_schema_cannot_state_the_cli_refuses(text: str, needle: str, tmp_path: Path) -> None:
    """The schema passes the document (it cannot see key order or repeats); the CLI refuses."""
    assert validator().is_valid(json.loads(text)), text
    line = cli_error(text, tmp_path)
    assert needle in line, line


def test_a_valid_document_passes_both(tmp_path: Path) -> None:
    """A scene with an axis rotation and a family shape passes the schema and the CLI."""
    text = (
        '{"dilate": {"difference": [{"mesh": "cube.obj"}, {"transform": {"mesh": "cube.obj"}, '
        '"rotate": {"axis": [0, 0, 1], "angle": 30}, "translate": [0.5, 0, 0]}]}, '
        '"radius": 0.1, "shape": "truncated-octahedron", "fit": "inside"}'
    )
    assert validator().is_valid(json.loads(text))
    (tmp_path / "cube.obj").write_text(CUBE_OBJ)
    scene = tmp_path / "scene.json"
    scene.write_text(text)
    run = subprocess.run(
        [str(dexmorph_binary()), "info", str(scene), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["format"] == "scene"
    # The cube, its transform, the difference and the dilation.
    assert (report["nodes"], report["leaves"]) == (4, 1)
