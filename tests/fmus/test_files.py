"""Files that parameters name are read only when they are regular, bounded, and never echoed."""

from __future__ import annotations

import json
import os
import re
import threading

import pytest

from fmus.cpg.neural import CpgConfigError, load_config
from fmus.files import describe, read_text
from fmus.sensors.walls import WallError, load_layout

SECRET = "root:x:0:0:SECRET-LINE:/root:/bin/bash"


def without_hanging(call, *args):
    """``call(*args)`` in a thread that must end within 10 s: a read that blocks fails
    the test instead of hanging it. Returns what it raised (or None)."""
    raised = []

    def target():
        try:
            call(*args)
        except Exception as exc:  # noqa: BLE001 - handed to the test
            raised.append(exc)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(10)
    assert not thread.is_alive(), f"{call.__name__}{args} blocked"
    return raised[0] if raised else None


def test_a_regular_file_is_read(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("0 0\n1 0\n")
    assert read_text(path, "a", 100) == "0 0\n1 0\n"


@pytest.mark.parametrize("kind", ["folder", "fifo", "device", "stdin"])
def test_what_is_not_a_regular_file_is_refused_without_blocking(tmp_path, kind):
    path = {"folder": tmp_path, "fifo": tmp_path / "fifo", "device": "/dev/zero", "stdin": "/dev/stdin"}[kind]
    if kind == "fifo":
        os.mkfifo(path)  # nobody writes to it: opening it to read would wait for ever
    raised = without_hanging(read_text, path, "x", 1000)
    assert isinstance(raised, ValueError) and str(raised) == "x: not a regular file"


def test_size_is_bounded_before_reading(tmp_path):
    path = tmp_path / "sparse.txt"
    with open(path, "wb") as file:
        file.truncate(50 * 2**20)  # 50 MB that take no disk
    with pytest.raises(ValueError, match=r"^x: file too large \(52428800 bytes, at most 1000\)$"):
        read_text(path, "x", 1000)


def test_other_faults_name_the_file_only(tmp_path):
    (tmp_path / "latin.txt").write_bytes(b"caf\xe9")
    with pytest.raises(ValueError, match="^x: not UTF-8 text$"):
        read_text(tmp_path / "latin.txt", "x", 100)
    with pytest.raises(ValueError, match="^x: no such file$"):
        read_text(tmp_path / "missing", "x", 100)


def test_json_values_are_described_not_repeated():
    assert [describe(v) for v in (None, True, 3, 2.5, "secret", [1, 2], {"a": 1})] == [
        "null",
        "true",
        "3",
        "2.5",
        "text",
        "a list of 2",
        "an object",
    ]


def test_a_file_that_is_no_layout_is_refused_without_echoing_it(tmp_path):
    path = tmp_path / "passwd"
    path.write_text(SECRET + "\n")
    with pytest.raises(WallError) as info:
        load_layout(path)
    message = str(info.value)
    assert message == f"walls '{path}': line 1: expected 2 numbers 'x y', got 1 field"
    assert "SECRET" not in message


def test_wall_layouts_and_cpg_configurations_are_read_that_way(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    assert str(without_hanging(load_layout, str(fifo))) == f"walls '{fifo}': not a regular file"
    assert str(without_hanging(load_config, "/dev/zero")) == "cpg config '/dev/zero': not a regular file"
    secret = tmp_path / "secret.json"
    secret.write_text(json.dumps({"segments": SECRET}))
    message = str(without_hanging(load_config, secret))
    assert re.fullmatch(r"cpg config: segments must be a whole number, got text \(in '.*secret\.json'\)", message)


def test_a_cpg_configuration_is_bounded_in_segments_and_reach():
    from fmus.cpg.lamprey import DEFAULT_CONFIG
    from fmus.cpg.neural import Network, parse_config

    with pytest.raises(CpgConfigError, match="segments must be at most 200, got 1000000"):
        parse_config({**DEFAULT_CONFIG, "segments": 1_000_000})
    far = dict(DEFAULT_CONFIG, connections=[dict(c, up=10**12, down=10**12) for c in DEFAULT_CONFIG["connections"]])
    network = Network(parse_config(far))  # a reach beyond the chain's ends costs nothing
    assert network.weights.shape == (2 * network.n_neurons, network.n_neurons)
