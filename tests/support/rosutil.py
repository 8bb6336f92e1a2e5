"""Helpers for in-process ROS tests: spin an executor until a condition holds."""

from __future__ import annotations

import time


def spin_until(executor, cond, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        executor.spin_once(timeout_sec=0.01)
    return cond()


def wait_for_subscribers(executor, publishers, timeout_s: float = 5.0) -> bool:
    return spin_until(
        executor, lambda: all(p.get_subscription_count() > 0 for p in publishers), timeout_s
    )


def final_only(keep):
    """A callback that passes on closed windows and final labels only: an open window's
    updates and provisional labels (docs/contract.md, early recognition) are left out."""

    def on_message(m) -> None:
        if not (getattr(m, 'open', False) or getattr(m, 'provisional', False)):
            keep(m)

    return on_message


class Listener:
    """A node in `context` that keeps every message of the given topics, with its own
    executor: `listener.got[topic]` is the list, `close()` tears both down. With
    `final_only`, open windows' updates and provisional labels are not kept."""

    def __init__(
        self, context, name: str, topics: dict, depth: int = 100, final_only: bool = False
    ):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node(name, context=context)
        self.got = {topic: [] for topic in topics}
        wrap = globals()['final_only'] if final_only else (lambda keep: keep)
        for topic, msg_type in topics.items():
            self.node.create_subscription(msg_type, topic, wrap(self.got[topic].append), depth)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _bad_of_its_type(value):
    """A value of `value`'s ROS type that no parameter of ours allows (None for a
    boolean: both are allowed): NaN, the most negative integer, 5000 characters."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return -(2**63)
    if isinstance(value, float):
        return float('nan')
    if isinstance(value, str):
        return 'x' * 5000
    return [_bad_of_its_type(value[0])] * len(value)


def sweep_parameter_changes(node, good: tuple[str, object]) -> None:
    """Set each parameter `node` declared beyond rclpy's own while it runs: its own value
    is taken; a bad one of its type is refused naming it, with what it allows; `good`
    (name, a valid value it does not have) is refused as read at start-up. Nothing
    changes."""
    from rclpy.parameter import Parameter

    from kroco_ros.core.parameters import shown_value
    from kroco_ros.nodes.params import READ_AT_START

    own = {'use_sim_time', 'start_type_description_service'}
    names = [n for n in node.list_parameters([], 0).names if n not in own]
    before = {p.name: p.value for p in node.get_parameters(names)}
    for name in names:
        value = before[name]
        value = value if isinstance(value, (bool, int, float, str)) else list(value)
        (r,) = node.set_parameters([Parameter(name, value=value)])
        assert r.successful, (name, r.reason)
        bad = _bad_of_its_type(value)
        if bad is not None:
            (r,) = node.set_parameters([Parameter(name, value=bad)])
            assert not r.successful and r.reason.startswith(f'parameter {name} = '), r.reason
            assert ': must be ' in r.reason and '\n' not in r.reason, r.reason
    name, value = good
    (r,) = node.set_parameters([Parameter(name, value=value)])
    assert (r.successful, r.reason) == (
        False,
        f'parameter {name} = {shown_value(value)}: {READ_AT_START}',
    )
    after = {p.name: p.value for p in node.get_parameters(names)}
    assert {
        k: list(v) if not isinstance(v, (bool, int, float, str)) else v for k, v in after.items()
    } == {
        k: list(v) if not isinstance(v, (bool, int, float, str)) else v for k, v in before.items()
    }
