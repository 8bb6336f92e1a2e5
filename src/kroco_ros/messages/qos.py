"""The QoS profiles of the graph's subscriptions and publishers, in one place.

Every publisher of this project is reliable (docs/contract.md "Topics"), so a default-QoS
subscriber connects. The only module of this package that imports rclpy at its top: the
nodes, the recorder, the player and the commands that join the graph import it; the
offline path (`kroco label`) never does.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: History of the sensor topics' subscriptions and of a bag's player and recorder:
#: 10 s of a 1 kHz wrench, 1.3 s of a 1 kHz recording replayed at 5x (7,650 messages/s).
#: A process waits for a core longer than 1,000 messages now and then on a loaded
#: machine, and a reliable KEEP_LAST history drops the oldest then, on the writer's side
#: as on the reader's (bench/bench_rates.py at load 8-10, 1 kHz replayed at 5x: 41 % of
#: the wrenches received with 1,000, all with 10,000; docs/performance.md).
SENSOR_DEPTH = 10_000


def sensor_qos(choice: str) -> QoSProfile:
    """The segmenter's sensor subscriptions (`sensor_qos`: 'reliable' or 'best_effort').
    Deep queues absorb bursts; best effort matches sensors that publish best effort,
    which a reliable subscriber never does."""
    reliability = (
        ReliabilityPolicy.BEST_EFFORT if choice == 'best_effort' else ReliabilityPolicy.RELIABLE
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=SENSOR_DEPTH,
        reliability=reliability,
        durability=DurabilityPolicy.VOLATILE,
    )


#: Windows and labels: a replay at speed or a segmenter catching up publishes a burst;
#: a thousand are kept on the way (publisher and subscriber), and the classifier's
#: callback only queues (nodes/classifier.py), so none is lost in the middleware.
BURST_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Corrections and receipts are kept, all of them: a teacher (or a script) may send a
#: burst faster than the callback runs, and none may be dropped by a queue depth.
ALL_KEPT = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)

#: A bag's recorder and player: contract publishers are reliable and volatile; a queue as
#: deep as the segmenter's sensor subscriptions lets a recorder or a fast replay absorb
#: bursts instead of dropping.
BAG_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=SENSOR_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: The player's /clock: only the latest time matters.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
