"""Recording and read-back of the interface topics, ROS-free: a thin layer over rosbags.

One job per module:

- :mod:`~pjm_sim.recording.messages`: the Jazzy typestore, :class:`MessageFactory` (the interface
  messages as typestore objects) and their CDR bytes (:func:`serialize`, :func:`deserialize`).
- :mod:`~pjm_sim.recording.packers`: the per-step messages packed straight from the numbers, one
  table-driven mechanism whose templates are rosbags' own bytes (``*Serializer``).
- :mod:`~pjm_sim.recording.bag`: :class:`BagWriter`, a :class:`rosbags.rosbag2.Writer` (version 9,
  MCAP or sqlite3) with every interface topic registered and the durability described below.
- :mod:`~pjm_sim.recording.series`: :class:`BagContents` and :class:`TopicSeries`, a run's topics as arrays
  (from a bag, or from the core engine's in-memory collector).
- :mod:`~pjm_sim.recording.reader`: :func:`read_bag`, the arrays the analysis needs.
- :mod:`~pjm_sim.recording.storage`: the bag flush, the one use of rosbags' writer internals.
- :mod:`~pjm_sim.recording.integrity`: whether an MCAP storage is whole (chunk CRCs, cuts).
- :mod:`~pjm_sim.recording.recovery`: :func:`recover_bag` for a bag left unclosed or damaged.

The recorder node writes the bytes of its raw subscriptions (:meth:`~BagWriter.write_raw`), the
core engine each state's messages at once (:meth:`~BagWriter.write_step`); for the same content
both give the same value bytes. Topics, layouts, QoS and the stamp rule are
:mod:`pjm_control.interface`'s; what a run's bag holds is in the README (`pjm run`).

Durability (README, "How a run can fail"): the writer puts complete MCAP chunks (sqlite3: committed
transactions) on disk, fsynced, at least every :data:`FLUSH_PERIOD_NS` of bag time, and keeps the
custom metadata known so far in :data:`OPEN_METADATA_FILE` beside the storage file until it closes.
The flush is the one use of rosbags' writer internals (:mod:`pjm_sim.recording.storage`).
A bag left unclosed by a kill, crash or power loss is rewritten by :func:`recover_bag`.
"""

from __future__ import annotations

from pjm_sim.recording.bag import FLUSH_PERIOD_NS, OPEN_METADATA_FILE, BagWriter, offered_qos
from pjm_sim.recording.errors import BagExistsError, DiskFullError, RecordingError
from pjm_sim.recording.integrity import Damage
from pjm_sim.recording.messages import MessageFactory, _typestore, deserialize, serialize
from pjm_sim.recording.packers import (
    ClockSerializer,
    JointStateSerializer,
    MarkerSerializer,
    MatrixSerializer,
    PointStampedSerializer,
    PoseStampedSerializer,
    TfSerializer,
    Vector3StampedSerializer,
    VectorSerializer,
)
from pjm_sim.recording.reader import read_bag, read_robot_description
from pjm_sim.recording.recovery import (
    META_RECOVERED_FROM,
    Recovery,
    StorageCheck,
    check_storage,
    recover_bag,
    recovered_path,
    unclosed_storage,
)
from pjm_sim.recording.series import BagContents, TopicSeries

__all__ = [
    'FLUSH_PERIOD_NS',
    'META_RECOVERED_FROM',
    'OPEN_METADATA_FILE',
    'BagContents',
    'BagExistsError',
    'BagWriter',
    'Damage',
    'DiskFullError',
    'ClockSerializer',
    'JointStateSerializer',
    'MarkerSerializer',
    'MatrixSerializer',
    'MessageFactory',
    'PointStampedSerializer',
    'PoseStampedSerializer',
    'RecordingError',
    'Recovery',
    'StorageCheck',
    'TfSerializer',
    'TopicSeries',
    'Vector3StampedSerializer',
    'VectorSerializer',
    '_typestore',
    'deserialize',
    'offered_qos',
    'read_bag',
    'read_robot_description',
    'recover_bag',
    'recovered_path',
    'serialize',
    'check_storage',
    'unclosed_storage',
]
