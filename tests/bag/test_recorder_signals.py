"""The recorder with ``use_sim_time:=true`` while /clock runs at 1 kHz: every SIGINT closes its bag
(issue 9, finding 13), and a gap in an episode's step sequence is warned about (finding 8).

Real processes over DDS: ``bag_helper.py mixed`` publishes /clock, /road_input,
/vehicle_state and /chatter at 1 kHz; recorder processes are started and
interrupted one after another at different moments (while the first messages
arrive, in the middle of the stream).  Each must exit with code 0 within 5 s
of its first SIGINT (:meth:`NodeProcess.stop` sends SIGKILL after that) and
leave a complete bag (the MCAP summary reads back).
"""
from __future__ import annotations

import signal
import time
from pathlib import Path

from bagtest_util import recorder, run_helper, spawn_helper, wait_until

from susp_ros.bag import BagReader
from susp_ros.bag.process import wait_for_bag
from susp_ros.rosenv import NodeProcess

TRIES = 16
#: what rcl printed for every line a node logged after SIGINT invalidated its context
ROSOUT_FAILED = "Failed to publish log message to rosout"
#: what bag_helper's mixed mode publishes (it waits for a subscriber of each)
TOPICS = ["/clock", "/road_input", "/vehicle_state", "/episode_result", "/chatter:std_msgs/msg/String"]


def _sim_time_recorder(env: dict[str, str], out: Path, log: Path) -> NodeProcess:
    topics = "[" + ",".join(f"'{t}'" for t in TOPICS) + "]"
    return NodeProcess("recorder", ["--ros-args", "-p", f"output_dir:={out}", "-p", "use_sim_time:=true",
                                    "-p", "idle_close:=0.0", "-p", f"topics:={topics}"], env=env, log=log)


def test_sigint_always_closes_the_bag_with_sim_time(tmp_path: Path, env: dict[str, str]) -> None:
    out = tmp_path / "bags"
    pub = None
    codes: list[int | None] = []
    try:
        for i in range(TRIES):
            log = tmp_path / f"recorder_{i}.log"
            rec = _sim_time_recorder(env, out, log)
            if pub is None:  # 5 minutes of messages at 1 kHz, from when the first recorder subscribed
                pub = spawn_helper(env, "mixed", str(tmp_path / "sent.json"), "--count", "300000", "--rate",
                                   "1000", "--no-result", "--no-out", log=tmp_path / "mixed.log")
            # the bag opens with the first message (the recorder's subscriptions matched the helper)
            def bag_open(log: Path = log, rec: NodeProcess = rec) -> bool:
                return "recording into" in log.read_text(errors="replace") or not rec.alive()

            wait_until(bag_open, 60, f"recorder {i} to open its bag")
            time.sleep((i % 4) * 0.15)  # interrupt at once, or 0.15 / 0.3 / 0.45 s into the stream
            t0 = time.monotonic()
            code = rec.stop(timeout=5.0, sig=signal.SIGINT)
            codes.append(code)
            assert code == 0, (i, code, time.monotonic() - t0, log.read_text(errors="replace")[-2000:])
            text = log.read_text(errors="replace")  # the bag's closing line, on the console only (issue 18)
            assert ROSOUT_FAILED not in text and "closed" in text.split("recording into")[-1], text[-2000:]
    finally:
        if pub is not None:
            pub.kill()
            pub.wait()
    bags = sorted(out.glob("episode_7*.mcap"))
    assert len(bags) == TRIES, bags
    for b in bags:
        with BagReader(b) as r:  # raises BagError for a bag without its summary
            assert r.message_count >= 0  # complete (a SIGINT right after the bag opened may leave it empty)


def test_recorder_warns_about_a_gap_in_the_step_sequence(tmp_path: Path, env: dict[str, str]) -> None:
    log = tmp_path / "recorder.log"
    rec = recorder(env, tmp_path / "bags", log, close_delay=0.2, topics=TOPICS)
    try:
        run_helper(env, "mixed", str(tmp_path / "sent.json"), "--count", "200", "--episode", "9",
                   "--skip", "50,51,52,120")
        bag = wait_for_bag(tmp_path / "bags" / "episode_9.mcap", timeout=20)
    finally:
        assert rec.stop(sig=signal.SIGINT) == 0, log.read_text()
    with BagReader(bag) as r:
        assert r.topics["/vehicle_state"].message_count == 196
        assert r.topics["/road_input"].message_count == 200
    text = log.read_text()
    assert "/vehicle_state: 3 message(s) of episode 9 missing before step 53" in text, text[-2000:]
    # (further warnings of a topic within 1 s are held back; the summary at shutdown counts them all)
    assert "messages lost while recording: /vehicle_state 4" in text, text[-2000:]
    assert "/road_input" not in text.split("messages lost while recording:")[-1], text[-2000:]
    assert ROSOUT_FAILED not in text, text[-2000:]
