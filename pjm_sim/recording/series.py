"""A run's interface topics as arrays, whatever their source (:class:`BagContents`, :class:`TopicSeries`).

:func:`~pjm_sim.recording.read_bag` produces them from a closed bag, the core engine's in-memory
collector (:mod:`pjm_sim.engines.steps`) straight from a run's numbers, with the same values bit for
bit: the analysis (:func:`pjm_sim.run_data.load_run`) has one code path for both sources.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pjm_sim.recording.errors import RecordingError

__all__ = ['BagContents', 'TopicSeries']

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TopicSeries:
    """One topic's messages as arrays, message axis first.

    Attributes:
        topic: The topic name.
        stamps_ns: int64 ``(N,)``: the header stamp, or the bag timestamp for unstamped topics.
        arrays: Float64 arrays by name: ``position``/``velocity`` ``(N, n)`` (JointState); ``xyz``
            ``(N, 3)`` (point, vector, pose position); ``xyzw`` ``(N, 4)`` (pose orientation); ``data``
            ``(N, n)`` or ``(N, rows, cols)`` (Float64MultiArray, by its layout); none for Clock.
    """

    topic: str
    stamps_ns: NDArray[np.int64]
    arrays: dict[str, FloatArray]

    def __len__(self) -> int:
        """The number of messages."""
        return int(self.stamps_ns.shape[0])

    def __getitem__(self, name: str) -> FloatArray:
        """The array called ``name``."""
        try:
            return self.arrays[name]
        except KeyError:
            raise RecordingError(f'{self.topic} has no array {name!r}; it has: {", ".join(self.arrays) or "none"}'
                                 ) from None

    def head(self, n: int) -> TopicSeries:
        """The first ``n`` messages."""
        return TopicSeries(self.topic, self.stamps_ns[:n], {k: v[:n] for k, v in self.arrays.items()})


@dataclass(frozen=True)
class BagContents:
    """The interface topics of a bag as arrays (see :func:`read_bag`).

    Attributes:
        path: The bag that was read (None: the series of a run kept in memory, no bag).
        custom_metadata: rosbag2 ``custom_data``.
        topics: Interface topic -> series, for every interface topic in the bag (empty ones too).
        joint_names: The names of the first /joint_states message (empty if there is none).
        notes: What in the bag disagrees with itself (message counts of metadata.yaml), one line each.
    """

    path: Path | None
    custom_metadata: dict[str, str]
    topics: dict[str, TopicSeries]
    joint_names: tuple[str, ...]
    notes: tuple[str, ...] = ()

    @property
    def message_count(self) -> dict[str, int]:
        """Messages per topic."""
        return {name: len(series) for name, series in self.topics.items()}

    def __getitem__(self, topic_name: str) -> TopicSeries:
        """The series of ``topic_name``."""
        try:
            return self.topics[topic_name]
        except KeyError:
            source = 'the run' if self.path is None else f'bag {str(self.path)!r}'
            raise RecordingError(f'{source} has no topic {topic_name!r}; it has: '
                                 f'{", ".join(self.topics) or "none"}') from None

    def __contains__(self, topic_name: object) -> bool:
        """Whether the bag has ``topic_name``."""
        return topic_name in self.topics
