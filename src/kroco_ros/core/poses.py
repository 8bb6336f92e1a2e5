"""The pose to condition a wrench with: the one of the wrench's own stamp while it is
still kept, else the latest.

The simulated drivers stamp a sample's pose and wrench alike. A node that takes both
conditions each wrench on a pose, and "the latest pose" depends on the order its executor
took the two topics' messages in: on a loaded machine the next sample's pose was sometimes
taken before this sample's wrench, and kroco-policy and kroco-conditioner (the same code)
then conditioned the same wrench on different poses (0.03 N apart, issue 24). By its
stamp, the pose is the same whatever the order. A real arm's pose comes with stamps of
its own (docs/contract.md "Sensor topics on real arms"): no pose has the wrench's stamp,
and the latest is used, as before.
"""

from __future__ import annotations

from collections import OrderedDict


class RecentPoses:
    """The last `keep` poses by stamp [ns]."""

    def __init__(self, keep: int = 32):
        self.keep = keep
        self._by_stamp: OrderedDict[int, object] = OrderedDict()
        self.latest = None

    def add(self, ns: int, pose) -> None:
        self._by_stamp[ns] = pose
        self._by_stamp.move_to_end(ns)
        while len(self._by_stamp) > self.keep:
            self._by_stamp.popitem(last=False)
        self.latest = pose

    def for_stamp(self, ns: int):
        """The pose stamped `ns`, else the latest (None before any)."""
        return self._by_stamp.get(ns, self.latest)
