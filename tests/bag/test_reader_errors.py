"""BagReader on damaged files: one BagError per kind of damage, with a message that says which.

The files are a good bag written by BagWriter, then damaged at known places (its MCAP layout:
leading magic, records, footer record of 29 bytes, trailing magic).  A fault that is not damage
(a bug raising TypeError) is not reported as a bad bag.
"""
from __future__ import annotations

import struct
from pathlib import Path

import pytest

import susp_ros.bag.reader as reader_mod
from susp_ros.bag import BagError, BagReader, BagWriter
from susp_ros.bag.reader import MCAP_MAGIC

FOOTER = 1 + 8 + 8 + 8 + 4  # opcode, record length, summary_start, summary_offset_start, summary_crc


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    p = tmp_path_factory.mktemp("good") / "good.mcap"
    with BagWriter(p, chunk_size=2048) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for k in range(200):
            w.write("/chatter", bytes([0, 1, 0, 0]) + struct.pack("<I", 8) + f"msg {k:04d}".encode(), k * 1_000_000)
    data = p.read_bytes()
    assert data[:8] == MCAP_MAGIC and data[-8:] == MCAP_MAGIC
    return data


def _file(tmp_path: Path, data: bytes) -> Path:
    p = tmp_path / "bag.mcap"
    p.write_bytes(data)
    return p


def _error(path: Path) -> str:
    with pytest.raises(BagError) as e, BagReader(path) as r:
        list(r.messages())
    assert str(path) in str(e.value)
    return str(e.value)


def test_good_bag_reads(tmp_path: Path, good: bytes) -> None:
    with BagReader(_file(tmp_path, good)) as r:
        assert r.topics["/chatter"].message_count == 200
        assert len(list(r.messages())) == 200


def test_empty_file(tmp_path: Path) -> None:
    assert "is empty (0 bytes)" in _error(_file(tmp_path, b""))


@pytest.mark.parametrize("data", [b"this is a text file, not a bag\n" * 3, b"\x89MCA", b"PK\x03\x04" + bytes(60)])
def test_not_mcap_names_what_the_file_starts_with(tmp_path: Path, data: bytes) -> None:
    msg = _error(_file(tmp_path, data))
    assert "is not an MCAP file" in msg and repr(data[:8]) in msg and repr(MCAP_MAGIC) in msg


@pytest.mark.parametrize("keep", [8, 200, 2 / 3, -1])
def test_truncated_says_how_to_recover(tmp_path: Path, good: bytes, keep: float) -> None:
    n = int(len(good) * keep) if isinstance(keep, float) else (len(good) + keep if keep < 0 else keep)
    msg = _error(_file(tmp_path, good[:n]))
    assert "truncated or was not closed" in msg and "susp bag recover" in msg


def test_summary_pointer_past_the_end_is_corrupt(tmp_path: Path, good: bytes) -> None:
    bad = bytearray(good)
    at = len(good) - len(MCAP_MAGIC) - FOOTER + 9  # the footer's summary_start
    bad[at:at + 8] = struct.pack("<Q", 1 << 40)
    assert "is corrupt: its footer or summary section cannot be read" in _error(_file(tmp_path, bytes(bad)))


def test_garbled_chunk_is_corrupt_when_its_messages_are_read(tmp_path: Path, good: bytes) -> None:
    bad = bytearray(good)
    mid = len(bad) // 3
    bad[mid:mid + 64] = b"\xff" * 64
    path = _file(tmp_path, bytes(bad))
    with BagReader(path) as r:  # the summary is intact: the bag opens
        assert r.topics["/chatter"].message_count == 200
    assert "is corrupt: cannot read its messages" in _error(path)


def test_a_bug_is_not_reported_as_a_damaged_bag(tmp_path: Path, good: bytes, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*_a: object, **_k: object) -> None:
        raise TypeError("a programming error")

    monkeypatch.setattr(reader_mod, "SeekingReader", broken)
    with pytest.raises(TypeError, match="a programming error"):
        BagReader(_file(tmp_path, good))
