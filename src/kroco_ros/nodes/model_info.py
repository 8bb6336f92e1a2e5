"""The running classifier's model, asked once by a node that shows labels to the teacher
(the console, `kroco watch`): its ask threshold (GetModelInfo.ask_below, chosen by `kroco
train` on held-out groups), so both ask the teacher where the model is unsure."""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node

#: Where the classifier offers its services (its node name; relative to a namespace).
CLASSIFIER_NODE = 'kroco_classifier'


def ask_when_known(node: Node, on_ask_below: Callable[[float], None], period_s: float = 0.5):
    """Ask the classifier's ~/get_model_info once it is there (polled every `period_s`),
    and call `on_ask_below(threshold)` with the answer; a model without one answers 0.
    Returns the timer (cancelled once asked)."""
    from kroco_msgs.srv import GetModelInfo

    client = node.create_client(GetModelInfo, f'{CLASSIFIER_NODE}/get_model_info')
    state: dict = {}

    def done(future) -> None:
        result = future.result()
        if result is not None:
            on_ask_below(float(result.ask_below))

    def poll() -> None:
        if 'future' in state or not client.service_is_ready():
            return
        state['future'] = client.call_async(GetModelInfo.Request())
        state['future'].add_done_callback(done)
        timer.cancel()

    timer = node.create_timer(period_s, poll)
    return timer
