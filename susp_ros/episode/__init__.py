"""The protocols of an episode without ROS: plain state machines with time injected, adapted by the nodes."""
from __future__ import annotations

from .lockstep import (
    AwaitReaders,
    CallReset,
    Done,
    EpisodeSettings,
    Fail,
    LockstepEpisode,
    LockstepPlant,
    NonlinearLockstepPlant,
    Phase,
    PublishClock,
    PublishFeedback,
    PublishState,
    ResetAnswer,
    StepsDone,
    Warn,
    build_plant,
    goal_error,
)

__all__ = ["AwaitReaders", "CallReset", "Done", "EpisodeSettings", "Fail", "LockstepEpisode", "LockstepPlant",
           "NonlinearLockstepPlant", "Phase", "PublishClock", "PublishFeedback", "PublishState", "ResetAnswer",
           "StepsDone", "Warn",
           "build_plant", "goal_error"]
