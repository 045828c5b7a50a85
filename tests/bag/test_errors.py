"""Bad files given to ``susp bag info|play|metrics`` (and the player node): one line naming the file, no traceback."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from bagtest_util import child_env, player, susp
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from susp_interfaces.msg import VehicleState

from susp_ros.bag import BagWriter
from susp_ros.cli import main


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad")
    good = d / "good.mcap"
    with BagWriter(good, chunk_size=2048) as w:
        w.add_topic("/vehicle_state", "susp_interfaces/msg/VehicleState")
        for k in range(200):
            w.write("/vehicle_state", serialize_message(VehicleState(step=k)), k * 1_000_000)
    data = good.read_bytes()
    files = {
        "truncated": d / "truncated.mcap",
        "not_mcap": d / "notes.mcap",
        "empty": d / "empty.mcap",
        "missing": d / "missing.mcap",
        "garbage_chunk": d / "garbage_chunk.mcap",
        "two_files_dir": d / "two",
    }
    files["truncated"].write_bytes(data[: len(data) * 2 // 3])
    files["not_mcap"].write_text("this is a text file, not a bag\n" * 10)
    files["empty"].write_bytes(b"")
    corrupt = bytearray(data)
    with open(good, "rb") as fh:  # the largest chunk, by the bag's own chunk index
        chunk = max(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_length)
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    # inside that chunk's compressed records: the summary intact, the chunk's data garbled (a third of
    # the file's length, as before, fell between chunks on a message index: play did not always notice)
    corrupt[mid:mid + 64] = b"\xff" * 64
    files["garbage_chunk"].write_bytes(bytes(corrupt))
    files["two_files_dir"].mkdir()
    shutil.copy(good, files["two_files_dir"] / "a.mcap")
    shutil.copy(good, files["two_files_dir"] / "b.mcap")
    return files


COMMANDS = [["info"], ["play", "--ack-timeout", "0"], ["metrics", "--json"]]


# "info" reads only the summary, which a garbage chunk leaves intact: that case is for play/metrics
CASES = [(k, c) for k in ["truncated", "not_mcap", "empty", "missing", "garbage_chunk", "two_files_dir"]
         for c in COMMANDS if not (k == "garbage_chunk" and c[0] == "info")]


@pytest.mark.parametrize("kind,command", CASES, ids=lambda v: v if isinstance(v, str) else v[0])
def test_bad_file_one_line_error(bad_files: dict[str, Path], kind: str, command: list[str],
                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = bad_files[kind]
    rc = main(["bag", command[0], str(path), *command[1:]])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(path) in lines[0] and "Traceback" not in err
    assert lines[0].startswith("susp bag: error: ")


def test_truncated_messages_say_how_to_recover(bad_files: dict[str, Path],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "info", str(bad_files["truncated"])]) == 2
    assert "susp bag recover" in capsys.readouterr().err


def test_processes_print_one_line(bad_files: dict[str, Path], tmp_path: Path) -> None:
    """The same through real processes: the susp command and the player executable."""
    env = child_env()
    p = susp(env, "bag", "info", str(bad_files["truncated"]))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and str(bad_files["truncated"]) in p.stderr
    pl = player(env, [str(bad_files["not_mcap"])], tmp_path / "player.log")
    assert pl.proc.wait(timeout=20) == 2
    pl.stop()
    out = (tmp_path / "player.log").read_text().strip()
    assert "Traceback" not in out and str(bad_files["not_mcap"]) in out and out.count("\n") == 0, out


def test_recover_rejects_non_mcap(bad_files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "recover", str(bad_files["not_mcap"])]) == 2
    err = capsys.readouterr().err
    assert str(bad_files["not_mcap"]) in err and "not an MCAP file" in err
