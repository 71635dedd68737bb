"""`lowpoly info --json` and the mesh JSON file: both validate against their versioned schemas, and the
schemas are documented field by field in docs/formats.md."""

import json
from pathlib import Path

import numpy as np
import pytest

from lowpoly import export, stylize
from lowpoly.cli import main
from lowpoly.errors import InputError
from lowpoly.info import info_dict, info_lines, schema
from lowpoly.mesh import Mesh

jsonschema = pytest.importorskip("jsonschema")
DOCS = Path(__file__).resolve().parents[1] / "docs" / "formats.md"


@pytest.fixture(scope="module")
def art():
    return stylize("example:coffee", faces=80, palette="slowly", seed=1, size=64)


def _validate(doc, name):
    jsonschema.Draft202012Validator.check_schema(schema(name))
    jsonschema.Draft202012Validator(schema(name)).validate(doc)


@pytest.mark.parametrize("ext", ["svg", "json"])
def test_info_json_validates(art, tmp_path, capsys, ext):
    p = export.save(art, tmp_path / f"m.{ext}")
    assert main(["info", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    _validate(d, "info")
    assert d["faces"] == art.n_faces and d["valid"] and d["problems"] == [] and d["source"] == str(p)
    assert d["palette"]["name"] == "slowly" and d["palette"]["faces_on_palette"] == 1.0
    assert d["fairness"] == pytest.approx(float(art.fairness.mean()), abs=1e-6)
    # the text report says the same
    assert main(["info", str(p)]) == 0
    assert capsys.readouterr().out.splitlines() == info_lines(export.load(p))


def test_info_json_of_a_broken_mesh_still_validates():
    # two triangles that overlap and leave a gap: invalid, and reported as such
    m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3], [3, 0]], [[0, 1, 2], [0, 2, 3], [4, 1, 2]], 4, 3)
    d = info_dict(m)
    _validate(d, "info")
    assert d["valid"] is False and d["problems"]


def test_a_schema_rejects_what_it_should(art):
    d = info_dict(art)
    bad = dict(d, faces=-1)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema("info"))
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({k: v for k, v in d.items() if k != "valid"}, schema("info"))


def test_mesh_json_validates_and_is_versioned(art, tmp_path):
    p = export.save(art, tmp_path / "m.json")
    d = json.loads(p.read_text())
    _validate(d, "mesh")
    assert d["format_version"] == 1
    old = {k: v for k, v in d.items() if k != "format_version"}  # files from before the field
    assert export.load(json.dumps(old).encode()).n_faces == art.n_faces
    with pytest.raises(InputError, match="newer than this lowpoly reads"):
        export.load(json.dumps(dict(d, format_version=2)).encode())


@pytest.mark.parametrize("name", ["info", "mesh"])
def test_every_field_is_documented(name):
    text = DOCS.read_text()
    s = schema(name)
    assert f"format version {s['properties']['format_version']['const']}" in text
    for field in s["properties"]:
        assert f"`{field}`" in text, f"docs/formats.md does not describe {name} field {field!r}"
    assert np.all([f"`{f}`" in text for f in s["required"]])
