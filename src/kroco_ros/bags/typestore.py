"""The rosbags type store for kroco bags: ROS 2 Jazzy plus kroco_msgs, from the real .msg files.

kroco_msgs is registered from the same .msg text rosidl built the installed package from
(share/kroco_msgs/msg, found through the ament index), so the RIHS01 hashes and the
definitions stored in a bag match what the live nodes use. From a source checkout without
an install the repository's msg_defs/msg is used instead. rclpy is not needed here.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import BagContentError, BagError

KROCO_PACKAGE = 'kroco_msgs'

_REPO_MSG_DIR = Path(__file__).resolve().parents[3] / 'msg_defs' / 'msg'


def kroco_msg_dir() -> Path:
    """Directory holding kroco_msgs' .msg files: installed share first, then the repo."""
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(KROCO_PACKAGE)) / 'msg')
    except Exception:
        pass
    # The venv's prefix is where the wheels and kroco_msgs are installed, even when
    # AMENT_PREFIX_PATH is not set (scripts run through .venv/bin/python).
    candidates.append(Path(sys.prefix) / 'share' / KROCO_PACKAGE / 'msg')
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / KROCO_PACKAGE / 'msg')
    candidates.append(_REPO_MSG_DIR)
    for d in candidates:
        if d.is_dir() and any(d.glob('*.msg')):
            return d
    raise BagError(
        f'cannot find the {KROCO_PACKAGE} .msg files (looked in '
        f'{", ".join(str(c) for c in candidates)})'
    )


@lru_cache(maxsize=1)
def kroco_typestore() -> Typestore:
    """Jazzy's standard types plus every kroco_msgs message (cached: it is immutable in use)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(kroco_msg_dir().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{KROCO_PACKAGE}/msg/{path.stem}'))
    store.register(types)
    return store


def msgdef_and_hash(msgtype: str, store: Typestore | None = None) -> tuple[str, str]:
    """The ros2msg definition (with its dependencies, as rosbag2 stores it) and RIHS01 hash."""
    store = store or kroco_typestore()
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return msgdef, store.hash_rihs01(msgtype)


def normalise_topic(topic: str) -> str:
    """'/wrench' and 'wrench' name the same contract topic; bags store absolute names."""
    return topic.lstrip('/')


def definition_hash(msgtype: str, msgdef: str) -> str:
    """RIHS01 hash of a type as a bag defines it, computed from the stored text alone (raises
    BagContentError if the text does not parse)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.EMPTY)
    try:
        store.register(parse_msgdef(msgtype, msgdef))
        return store.hash_rihs01(msgtype)
    except Exception as e:
        raise BagContentError(
            f'stored definition of {msgtype} cannot be parsed: {e}'.replace('\n', ' ')
        ) from None


def parse_msgdef(msgtype: str, msgdef: str) -> dict:
    """All types of a rosbag2 ros2msg definition: the type first, then each dependency
    after a line of '=' and a 'MSG: pkg/Name' line."""
    from rosbags.typesys.msg import get_types_from_msg

    types: dict = {}
    name = msgtype
    for part in msgdef.split('=' * 80 + '\n'):
        text = part
        if part.startswith('MSG: '):
            head, _, text = part.partition('\n')
            name = head[5:].strip()
            if '/msg/' not in name:
                pkg, _, short = name.partition('/')
                name = f'{pkg}/msg/{short}'
        types.update(get_types_from_msg(text, name))
    return types
