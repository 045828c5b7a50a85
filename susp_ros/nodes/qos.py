"""The QoS profiles of the graph's topics (names: :mod:`susp_ros.topics`).

* Lockstep topics (``/road_input``, ``/vehicle_state``, ``/actuator_command``):
  reliable, volatile, keep-last with a depth of a whole 10 s episode at 1 kHz
  (``qos_depth``, default 10000), so neither a slow subscriber (the metrics
  node, a recorder, ``ros2 topic echo``) loses a sample nor does the writer
  block the loop.  ``ros2 topic echo`` and a recorder subscribe with matching
  (reliable or best-effort) QoS.
* ``/clock`` (``clock_qos``): reliable, volatile, keep-last ``qos_depth`` like the
  lockstep topics, so that a slow recorder gets every clock sample of an
  episode (a keep-last 10 writer dropped 30 to 935 of 1001 under load);
  rclpy's time source subscribes best-effort, which matches a reliable
  publisher.
* ``/episode_result`` (``result_qos``): reliable, transient-local, keep-last 1,
  so a client that subscribes after the episode gets the *latest* result
  (``ros2 topic echo /episode_result --once``; a deeper history replays the
  oldest first).  Every reader outside the graph acknowledged each result
  before the next episode starts (:func:`susp_ros.dds.flush`), so nobody misses one.
* ``/iso_metrics/progress`` (``small_qos``): reliable, volatile, keep-last 10000
  (``progress_period`` can be as short as 1 ms; a slow recorder loses none).
  A deep keep-last history costs memory only as samples are kept, and a
  reliable keep-last writer never waits for a slow reader.
* ``/optimizer/progress``: reliable, transient-local, keep-last 1000 (a late client sees the whole run).
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["lockstep_qos", "result_qos", "clock_qos", "progress_qos", "small_qos"]


def lockstep_qos(depth: int = 10000) -> QoSProfile:
    """Reliable keep-last(depth) volatile: lossless for an episode, never blocking the loop."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def result_qos(depth: int = 1) -> QoSProfile:
    """Reliable transient-local keep-last(depth): a late subscriber gets the latest ``depth`` results."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock_qos(depth: int = 10000) -> QoSProfile:
    """QoS of the ``/clock`` publisher: as :func:`lockstep_qos`, lossless for a 10 s episode at 1 kHz."""
    return lockstep_qos(depth)


def progress_qos() -> QoSProfile:
    """Reliable transient-local keep-last(1000): a client that subscribes late still sees the history."""
    return result_qos(1000)


def small_qos() -> QoSProfile:
    """Reliable keep-last(10000) volatile: topics of an episode that a slow recorder must not lose."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
