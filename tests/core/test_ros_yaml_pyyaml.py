"""The core's ROS map YAML reader (yaml-cpp, as map_server reads the file)
against PyYAML, an independent YAML parser (libyaml's): the same files give
the same values, and the files PyYAML refuses as YAML the core refuses too.

Only spellings both YAML versions read alike are compared (PyYAML is YAML 1.1:
"5e-2" is a string there and "1_0" a number; yaml-cpp converts numbers with
a C-locale decimal read); the few places the core differs on purpose are
tested at the end.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mmp_astar import _core
from mmp_astar.errors import InputError
from mmp_astar.maps import load_map

from repo_paths import REPO

DEFAULTS = {"resolution": 1.0, "occupied_thresh": 0.65, "free_thresh": 0.196, "negate": 0, "mode": "trinary"}

# Real YAML that map_server reads and the flat "key: value" reader did not
# (or read otherwise): comments, quotes, escapes, block and flow lists,
# anchors, document markers, a BOM, CRLF, block scalars, extra keys.
DOCUMENTS = {
    "map_saver": "image: m.pgm\nresolution: 0.050000\norigin: [-10.000000, -10.000000, 0.000000]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n",
    "nav2_saver": "image: m.pgm\nmode: trinary\nresolution: 0.05\norigin: [-1.24, -2.5, 0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.25\n",
    "comments_and_quotes": "# a map\nimage: 'my #map.pgm'   # the image\nresolution: \"0.1\"  # quoted\n"
    "mode: 'Scale'\nnegate: \"1\"\n",
    "block_origin": "image: m.pgm\norigin:\n  - 1.5\n  - -2.25\n  - 0.0\nresolution: 0.5\n",
    "indented_block_origin": "origin:\n    -   3.0\n    -   4.0\n    -   0.0\nimage: m.pgm\n",
    "anchor_alias": "defaults: &o [0.5, 0.25, 0.0]\nimage: m.pgm\norigin: *o\nresolution: &r 0.125\nspare: *r\n",
    "markers": "%YAML 1.1\n---\nimage: m.pgm\nresolution: 1.0e-2\n...\n",
    "crlf": "image: m.pgm\r\nresolution: 0.05\r\norigin: [1.0, 2.0, 0.0]\r\nnegate: 0\r\n",
    "bom": "\ufeffimage: m.pgm\nresolution: 0.2\n",
    "escapes": 'image: "caf\\u00e9 \\"x\\".pgm"\nresolution: 0.05\n',
    "folded_image": "image: >-\n  folded\n  name.pgm\nresolution: 0.05\n",
    "literal_image": "image: |-\n  literal.pgm\nresolution: 0.05\n",
    "flow_mapping_extra": "image: m.pgm\nmeta: {by: someone, tags: [a, b], nested: {x: 1}}\nresolution: 0.05\n",
    "booleans": "image: m.pgm\nnegate: true\nmode: scale\n",
    "negate_off": "image: m.pgm\nnegate: off\n",
    "negate_yes": "image: m.pgm\nnegate: yes\n",
    "hash_in_word": "image: a#b.pgm\nresolution: 0.05 # metres\n",
    "key_spacing": "image    :    m.pgm\nresolution :    0.3\n",
    "signs": "image: m.pgm\norigin: [+1.5, -0.0, -0.0]\nresolution: +0.5\nfree_thresh: .1\noccupied_thresh: 1.\n",
    "ints": "image: m.pgm\nresolution: 2\norigin: [1, -2, 0]\noccupied_thresh: 1\nfree_thresh: 0\n",
    "unicode_names": "image: карта.pgm\nresolution: 0.05\n",
    "trailing_spaces": "image: m.pgm   \nresolution: 0.05   \n\n\n",
    "empty_lines_and_comments": "\n\n# one\n\n  # two\nimage: m.pgm\n\n# three\n",
}

# Not YAML to PyYAML, and not to the core either.
BAD_YAML = {
    "unclosed_flow": "image: m.pgm\norigin: [1, 2, 0\n",
    "tab_indent": "image: m.pgm\n\tresolution: 1\n",
    "undefined_alias": "image: m.pgm\norigin: *nowhere\n",
    "two_documents": "image: m.pgm\n---\nimage: n.pgm\n",
    "outdented": "  resolution: 1\nimage: m.pgm\n",
    "no_colon_space": "image: m.pgm\nresolution :0.05\n",
    "word_line": "image: m.pgm\nodd line\n",
    "list_line": "image: m.pgm\n- list\n",
    "after_end": "image: m.pgm\n...\n[[[\n",
}


def write(tmp_path: Path, text: str) -> str:
    path = tmp_path / "m.yaml"
    path.write_bytes(text.encode("utf-8"))
    return str(path)


def expected_values(doc: dict) -> dict:
    """What the loader makes of PyYAML's reading: numbers as floats, the
    defaults for absent keys, mode in lower case, negate 0/1 or a boolean."""
    out = {"image": doc["image"]}
    for key in ("resolution", "occupied_thresh", "free_thresh"):
        out[key] = float(doc.get(key, DEFAULTS[key]))
    negate = doc.get("negate", 0)
    out["negate"] = negate if isinstance(negate, bool) else int(negate) == 1
    out["mode"] = str(doc.get("mode", "trinary")).lower()
    out["origin"] = tuple(float(v) for v in doc["origin"]) if "origin" in doc else None
    out["has_resolution"] = "resolution" in doc
    return out


def core_values(info) -> dict:
    return {
        "image": info.image,
        "resolution": info.resolution,
        "occupied_thresh": info.occupied_thresh,
        "free_thresh": info.free_thresh,
        "negate": info.negate,
        "mode": info.mode,
        "origin": info.origin,
        "has_resolution": info.has_resolution,
    }


@pytest.mark.parametrize("name", sorted(DOCUMENTS))
def test_the_core_reads_what_pyyaml_reads(tmp_path, name):
    text = DOCUMENTS[name]
    doc = yaml.safe_load(text)
    for key in ("resolution", "occupied_thresh", "free_thresh"):  # a spelling both read as a number
        assert key not in doc or isinstance(doc[key], (int, float, str)), (name, key)
    assert core_values(_core.read_ros_map_yaml(write(tmp_path, text))) == expected_values(doc), name


def test_the_shipped_and_seed_maps_read_as_pyyaml_reads_them():
    files = [REPO / "examples" / "rooms.yaml", *sorted((REPO / "cpp" / "fuzz" / "corpus" / "ros_yaml").glob("*.yaml"))]
    read = 0
    for path in files:
        try:
            info = _core.read_ros_map_yaml(str(path))
        except InputError:
            continue  # seeds of refusals (negate with raw, two documents, ...): tested in C++
        try:
            doc = yaml.safe_load(path.read_text(encoding="utf-8-sig"))
        except yaml.constructor.ConstructorError:
            continue  # a list as a key: YAML, but no Python dict
        assert core_values(info) == expected_values(doc), path
        read += 1
    assert read >= 3


@pytest.mark.parametrize("name", sorted(BAD_YAML))
def test_what_pyyaml_refuses_as_yaml_the_core_refuses(tmp_path, name):
    text = BAD_YAML[name]
    with pytest.raises(yaml.YAMLError):
        yaml.safe_load(text)
    path = write(tmp_path, text)
    with pytest.raises(InputError) as exc:
        _core.read_ros_map_yaml(path)
    message = str(exc.value)
    assert message.startswith(path + ": ") and "\n" not in message, message


# Where the core differs from PyYAML on purpose, one clear line each.
@pytest.mark.parametrize(
    "text, message",
    [
        # YAML 1.2 and PyYAML take a lone CR as a line break; yaml-cpp does not, so map_server would misread it
        ("image: m.pgm\rresolution: 0.05\r", "line 1 ends with a lone CR"),
        # a key given twice: PyYAML keeps the last, yaml-cpp the first; YAML says keys are unique
        ("image: a.pgm\nimage: b.pgm\n", "key 'image' is given twice"),
        # YAML 1.1 numbers with '_' (PyYAML: 10.5) are no numbers to yaml-cpp's conversion
        ("image: m.pgm\nresolution: 1_0.5\n", "resolution must be a number"),
    ],
)
def test_deliberate_differences_from_pyyaml(tmp_path, text, message):
    yaml.safe_load(text)  # PyYAML reads it
    path = write(tmp_path, text)
    with pytest.raises(InputError) as exc:
        _core.read_ros_map_yaml(path)
    assert str(exc.value) == f"{path}: {message}" or str(exc.value).startswith(f"{path}: {message}")


def test_an_unclosed_quote_reads_to_the_end_of_the_file_as_in_map_server(tmp_path):
    # PyYAML refuses it; yaml-cpp (so map_server) reads the quoted name on to
    # the end of the file, a name no image has: the load fails in one line.
    text = "resolution: 0.05\nimage: 'm.pgm\n"
    with pytest.raises(yaml.YAMLError):
        yaml.safe_load(text)
    path = write(tmp_path, text)
    (tmp_path / "m.pgm").write_bytes(b"P5 1 1 255\n\xff")
    with pytest.raises(InputError) as exc:
        load_map(path)
    assert str(exc.value) == f"{tmp_path}/m.pgm : cannot read file (No such file or directory)"
