"""The messages a subscription holds that its executor has not called back yet, taken now.

The node's answer loop (``serve/answer_loop.py``) takes them into its input queue with each new
track state, so a burst that arrives during an answer is superseded per track there rather
than answered stale from the DDS reader queue. rclpy has no public take outside its executor;
this is the call its executors and ``rclpy.wait_for_message`` make on the subscription's public
``handle`` (``Subscription.handle.take_message``), the one such call in the package.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any


def waiting_messages(sub: Any, limit: int, on_error: Callable[[Exception], None]) -> Iterator[Any]:
    """Take up to ``limit`` messages waiting in ``sub`` (an rclpy ``Subscription``), in order.

    Args:
        sub: the subscription.
        limit: at most this many (its history depth).
        on_error: told when taking fails (e.g. the subscription destroyed at shutdown); the
            iteration then ends.

    Yields:
        The messages (of ``sub.msg_type``).
    """
    for _ in range(limit):
        try:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
        except Exception as exc:
            on_error(exc)
            return
        if taken is None:
            return
        yield taken[0]
