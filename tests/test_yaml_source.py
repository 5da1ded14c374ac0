import time

import pytest

from bsn.errors import SpecError
from bsn.spec.yaml_source import MAX_FILE_BYTES, load_yaml


def _problems(path):
    with pytest.raises(SpecError) as info:
        load_yaml(path)
    return info.value.problems


def test_positions_are_recorded(write_spec):
    path = write_spec("""
        name: x
        tactics:
          - name: a
            actuators: [1, 2]
    """)
    data, source = load_yaml(path)
    assert data["tactics"][0]["actuators"] == [1, 2]
    assert source.locate(("tactics", 0, "actuators", 1)) == (4, 20)
    assert source.locate(("tactics", 0, "name"), key=True) == (3, 5)
    assert source.locate(("tactics", 0, "missing", 3)) == (3, 5)  # nearest ancestor


def test_syntax_error_has_position(write_spec):
    path = write_spec("name: x\ntactics: [a, b\nrobot: 1\n")
    (p,) = _problems(path)
    assert p.message.startswith("YAML syntax error")
    assert p.line == 3 and p.file == str(path)


def test_python_tags_are_refused(write_spec):
    path = write_spec("name: !!python/object/apply:os.system ['echo pwned']\n")
    (p,) = _problems(path)
    assert "tag" in p.message and "python/object" in p.message
    assert (p.line, p.col) == (1, 7)


def test_alias_bomb_is_refused_quickly(write_spec):
    lines = ['a0: &a0 ["x","x","x","x","x","x","x","x","x","x"]']
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 10) + "]")
    path = write_spec("\n".join(lines) + "\n")
    start = time.perf_counter()
    (p,) = _problems(path)
    assert time.perf_counter() - start < 5
    assert "alias bomb" in p.message


def test_recursive_alias_is_refused(write_spec):
    path = write_spec("a: &a [*a]\n")
    (p,) = _problems(path)
    assert "alias bomb" in p.message or "recursive" in p.message.lower()


def test_oversized_file_is_refused(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * (MAX_FILE_BYTES + 10) + "\n")
    (p,) = _problems(path)
    assert "limited" in p.message and (p.line, p.col) == (1, 1)


def test_missing_file(tmp_path):
    (p,) = _problems(tmp_path / "nope.yaml")
    assert p.message == "file not found" and p.file.endswith("nope.yaml")


def test_duplicate_key(write_spec):
    path = write_spec("name: a\nname: b\n")
    (p,) = _problems(path)
    assert "duplicate key 'name'" in p.message and p.line == 2


def test_runaway_nesting_is_a_message_whichever_check_sees_it_first(tmp_path):
    """PyYAML's composer recurses per level: past Python's recursion limit it is our message instead of a
    RecursionError; under a higher limit (torch.compile raises it) our own depth check refuses it."""
    path = tmp_path / "deep.yaml"
    path.write_text("tactics: " + "[" * 500 + "]" * 500 + "\n")
    with pytest.raises(SpecError, match="nests deeper than 64 levels|more than 100000 nodes or 64 levels"):
        load_yaml(path)
