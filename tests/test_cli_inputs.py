"""Hostile input files and option values (issue 26): every one is bad input, exit ``2`` with one
line on stderr that names the file or the option, one JSON object with ``--json``, and no
numeric warning; nothing runs before the check, no cluster starts.

The table runs through :func:`nsmlib.cli.main` in this process; the files are real files
written here, the network a real ONNX file.
"""

from __future__ import annotations

import json
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from nsmlib import validate
from nsmlib.cli import _run_quietly, main
from nsmlib.design import DesignSpace
from nsmlib.errors import InputError
from nsmlib.io.export import to_onnx
from nsmlib.io.vectors import MAX_ENTRIES, read_vector
from nsmlib.network import random_mlp


def _npy_claiming(path: Path, entries: int) -> None:
    """A real ``.npy`` header that claims ``entries`` float64 values, followed by 64 bytes."""
    header = f"{{'descr': '<f8', 'fortran_order': False, 'shape': ({entries},), }}"
    header += " " * (127 - 10 - len(header)) + "\n"
    head = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1")
    path.write_bytes(head + b"\0" * 64)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    net = random_mlp([2, 6, 6, 3], seed=3)
    to_onnx(net, d / "net.onnx")
    _npy_claiming(d / "huge.npy", 10**11)
    np.save(d / "short.npy", np.zeros(100))
    (d / "short.npy").write_bytes((d / "short.npy").read_bytes()[:-16])  # cut short
    np.save(d / "pickle.npy", np.array([1, "a", None], dtype=object), allow_pickle=True)
    np.save(d / "complex.npy", np.array([1 + 2j, 3, 4]))
    (d / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (d / "bigint.json").write_text("[1" + "0" * 400 + ", 1, 1]")  # the integer 1e400
    (d / "bigfloat.json").write_text("[1e400, 1, 1]")
    (d / "scalar.json").write_text("0.5")
    np.save(d / "scalar.npy", np.float64(0.5))
    (d / "bool.json").write_text("[true, false, true]")
    (d / "object.json").write_text('{"nothing": [1, 2, 3]}')
    (d / "binary.csv").write_bytes(b"0.1,0.2,\xff\xfe\n")
    (d / "big.csv").write_text("1e400,1,1\n")
    return d, net, ",".join(f"{v:.6f}" for v in net.forward([0.3, 0.6]))


# (command, options, words the one stderr line holds); "{d}" is the folder of the files
CASES = [
    ("invert", {"--target": "{d}/huge.npy"}, ["huge.npy", "100,000,000,000 entries"]),
    ("invert", {"--target": "{d}/short.npy"}, ["short.npy", "cut short"]),
    ("invert", {"--target": "{d}/pickle.npy"}, ["pickle.npy", "never loads"]),
    ("invert", {"--target": "{d}/complex.npy"}, ["complex.npy", "not real numbers"]),
    ("invert", {"--target": "{d}/deep.json"}, ["deep.json", "100,000 levels deep"]),
    ("invert", {"--target": "{d}/bigint.json"}, ["bigint.json", "too large"]),
    ("invert", {"--target": "{d}/bigfloat.json"}, ["bigfloat.json", "too large for a float"]),
    ("invert", {"--target": "{d}/scalar.json"}, ["target has 1 entries", "3 outputs"]),
    ("invert", {"--target": "{d}/scalar.npy"}, ["target has 1 entries", "3 outputs"]),
    ("invert", {"--target": "{d}/bool.json"}, ["bool.json", "bool values"]),
    ("invert", {"--target": "{d}/object.json"}, ["object.json", "'target'"]),
    ("invert", {"--target": "{d}/binary.csv"}, ["binary.csv", "not UTF-8"]),
    ("invert", {"--target": "{d}/big.csv"}, ["big.csv", "too large"]),
    ("invert", {"--seed": "-1"}, ["--seed", "2**32"]),
    ("invert", {"--seed": str(2**32)}, ["--seed", "2**32"]),
    ("invert", {"--target": "1e300,1,1"}, ["target", "too large to solve"]),
    ("invert", {"--lower": "-1e300", "--upper": "1e300"}, ["--lower", "too large to solve"]),
    ("invert", {"--upper": "1e300"}, ["--upper", "1e+300 is too large to solve"]),
    ("invert", {"--upper": "1e7"}, ["--upper", "at most 1e+06"]),
    ("invert", {"--sum": "1e300"}, ["--sum", "too large to solve"]),
    ("robustness", {"--upper": "1e300"}, ["--upper", "too large to solve"]),
    ("bounds", {"--scheduler": "not a url"}, ["--scheduler", "'not a url'"]),
    ("bounds", {"--scheduler": "http://head:8786"}, ["--scheduler", "unknown protocol"]),
    ("bounds", {"--scheduler": "head:99999"}, ["--scheduler", "port 99999"]),
    ("bounds", {"--lower": "-1e300"}, ["--lower", "too large to solve"]),
    ("batch", {"--scheduler": "not a url"}, ["--scheduler", "not a scheduler address"]),
    ("batch", {"--seed": "-1"}, ["--seed"]),
    ("batch", {"--targets": "{d}/huge.npy"}, ["huge.npy", "entries"]),
    ("batch", {"--targets": "1e300,1,1"}, ["--targets", "too large to solve"]),
    ("batch", {"--out": "{d}"}, ["--out", "is a folder"]),
    ("batch", {"--out": "{d}/no/such/folder/rows.jsonl"}, ["--out", "does not exist"]),
    ("batch", {"--out": "/proc/x"}, ["--out", "cannot write /proc/x"]),
    ("batch", {"--out": "/dev/full"}, ["--out", "/dev/full", "not a regular file"]),
]


def _base(command: str, target: str, d: Path) -> dict[str, str]:
    if command == "invert":
        return {"--target": target, "--time-limit": "5", "--threads": "1"}
    if command == "bounds":
        return {"--method": "milp", "--workers": "1"}
    if command == "robustness":
        return {"--design": "0.3,0.6", "--target": target, "--eps": "0.05"}
    return {"--targets": target, "--out": str(d / "rows.jsonl"), "--workers": "1"}


def _argv(command: str, model: Path, options: dict[str, str]) -> list[str]:
    out = [command, str(model)]
    for k, v in options.items():
        out += [f"{k}={v}"] if v.startswith("-") else [k, v]
    return [*out, "--json"]


@pytest.mark.parametrize(
    "command, bad, words",
    CASES,
    ids=[f"{c}-{'-'.join(f'{k}={v}' for k, v in b.items())}" for c, b, _ in CASES],
)
def test_hostile_input_is_one_clean_line(files, capsys, command, bad, words):
    d, _, target = files
    options = {**_base(command, target, d), **{k: v.format(d=d) for k, v in bad.items()}}
    rc = main(_argv(command, d / "net.onnx", options))
    out, err = capsys.readouterr()
    assert rc == 2, (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nsmlib: error:"), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert "Warning" not in err and "Traceback" not in err
    obj = json.loads(out)  # exactly one JSON object, nothing else
    assert obj == {"status": "error", "message": lines[0].removeprefix("nsmlib: error: ")}
    assert not (d / "rows.jsonl").exists()  # nothing was written, nothing ran


def test_a_scalar_file_is_one_value(files):
    d = files[0]
    np.testing.assert_array_equal(read_vector(str(d / "scalar.json"), "target"), [0.5])
    np.testing.assert_array_equal(read_vector(str(d / "scalar.npy"), "target"), [0.5])


def test_a_header_within_the_cap_but_beyond_the_file_is_cut_short(tmp_path):
    _npy_claiming(tmp_path / "a.npy", MAX_ENTRIES)  # allowed count, 64 bytes of data
    with pytest.raises(InputError, match="a.npy.*cut short"):
        read_vector(str(tmp_path / "a.npy"), "target")


def test_json_within_the_limits_still_reads(tmp_path):
    (tmp_path / "t.json").write_text('{"target": [[1, 2.5e3, -3], [4, 5, 6e-300]]}')
    arr = read_vector(str(tmp_path / "t.json"), "targets", matrix=True)
    np.testing.assert_array_equal(arr, [[1, 2500, -3], [4, 5, 6e-300]])


def test_fortran_order_npy_reads_as_saved(tmp_path):
    a = np.asfortranarray(np.arange(6, dtype=np.float32).reshape(2, 3))
    np.save(tmp_path / "f.npy", a)
    np.testing.assert_array_equal(read_vector(str(tmp_path / "f.npy"), "t", matrix=True), a)


@pytest.mark.parametrize(
    "address",
    ["tcp://127.0.0.1:8786", "tls://head.example.org:8786", "head:8786", "[::1]:8786",
     "tcp://[::1]:8786", "inproc://10.0.0.1/4242/1", "ucx://head:13337"],
)  # fmt: skip
def test_scheduler_addresses_dask_takes_pass(address):
    assert validate.scheduler(address, "--scheduler") == address


@pytest.mark.parametrize("address", ["not a url", "head", "tcp://head", "tcp://:8786", ""])
def test_scheduler_addresses_dask_refuses_fail(address):
    with pytest.raises(InputError, match="--scheduler"):
        validate.scheduler(address, "--scheduler")


def test_the_api_gets_the_same_magnitude_limit():
    with pytest.raises(InputError, match="upper: 1e\\+300 is too large to solve"):
        DesignSpace.create(2, 0, 1e300)
    with pytest.raises(InputError, match="total: .* too large to solve"):
        DesignSpace.create(2, 0, 1, total=-1e9)
    lim = validate.VALUE_MAX
    assert DesignSpace.create(2, -lim, lim, total=lim).total == lim  # the limit itself is fine
    import nsmlib

    net = random_mlp([2, 4, 1], seed=0)
    with pytest.raises(InputError, match="target: .* too large to solve"):
        nsmlib.InverseProblem(net, [1e12], 0, 1)


def test_numeric_warnings_never_reach_stderr(capsys):
    """The wrapper of every command: overflow, invalid values and RuntimeWarnings are quiet."""

    class Args:
        @staticmethod
        def func(args) -> int:
            big = np.array([1e308]) * 10  # overflow
            _ = np.array([0.0]) / 0.0  # invalid
            warnings.warn("a numeric warning", RuntimeWarning, stacklevel=1)
            return int(np.isinf(big[0]))

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # anything that escaped would raise here
        assert _run_quietly(Args()) == 1
    assert capsys.readouterr().err == ""
    assert np.geterr()["over"] != "ignore"  # numpy's settings are restored afterwards
