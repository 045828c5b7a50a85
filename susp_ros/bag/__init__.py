"""MCAP bags of trials: rosbag2-compatible writing, reading, recovery and playback.

Files written here follow rosbag2's MCAP storage layout (profile ``ros2``,
``ros2msg`` schemas with every nested definition, ``cdr`` messages, channel
metadata ``offered_qos_profiles`` and ``topic_type_hash``, zstd chunks,
message indexes and summary), so ``ros2 bag``, Foxglove and the ``rosbags``
package read them.

Modules
-------
``definitions``  schema text and RIHS01 hash of a type, found like rosbag2 (no ROS import)
``writer``       :class:`BagWriter`: one ``.mcap`` file
``reader``       :class:`BagReader`, :func:`read_trial`: topics, messages, trial record
``recover``      :func:`recover`: complete chunks of a killed recording into a new file
``episodes``     one bag per episode / one bag for all (used by the ``recorder`` node)
``trial``        the ``susp_trial`` metadata record built from an EpisodeResult
``typesupport``  message classes by name, stamps from CDR bytes, QoS YAML (needs rclpy)
``player``       :func:`play`: republish a bag with its original timing (needs rclpy)
``analysis``     rebuild states from ``/vehicle_state`` for metrics and plots
``process``      start a recorder child process and wait until it is subscribed

Only the rclpy-free parts are imported here; import ``typesupport``,
``player`` and ``process`` explicitly.
"""
from __future__ import annotations

from ..errors import BagError
from .definitions import MessageDefinition, message_definition, type_hash
from .reader import TRIAL_METADATA, BagMessage, BagReader, TopicInfo, read_trial
from .recover import RecoveryReport, recover
from .writer import BagWriter

__all__ = [
    "BagError",
    "BagWriter",
    "BagReader",
    "BagMessage",
    "TopicInfo",
    "TRIAL_METADATA",
    "read_trial",
    "recover",
    "RecoveryReport",
    "MessageDefinition",
    "message_definition",
    "type_hash",
]
