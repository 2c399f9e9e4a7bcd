"""The one rclpy harness: a context of its own with executors spinning in background threads.

Tests, benchmarks, the demo and ``trajset evaluate --through-node`` run nodes in this process
through :class:`RosContext` (``rclpy.init`` on a fresh ``Context``, an executor per spinning
thread, everything destroyed and shut down on :meth:`RosContext.close`), and a
``trajset_node`` with its client through :func:`in_process_node`. Besides this module only
the node's own process (``ros/node_process.py``) initialises rclpy. Set the DDS environment
(``ros/env.py``) before importing this module.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from trajset_ros.ros.client import NodeClient, wait_until
from trajset_ros.ros.node import TrajsetNode


class RosContext:
    """An isolated rclpy context with one executor spinning in a background thread.

    Nodes made with :meth:`node` or handed to :meth:`add` are spun by that executor;
    :meth:`spin_apart` gives nodes an executor (and thread) of their own, as the node's
    ``main()`` would. :meth:`close` (or leaving the ``with`` block) destroys every node,
    shuts the executors down and the context.

    Args:
        threads: the main executor's threads (1: single-threaded).
        args: ROS arguments for ``rclpy.init``.
    """

    def __init__(self, threads: int = 1, args: Sequence[str] = ()) -> None:
        self.context = Context()
        rclpy.init(args=list(args), context=self.context)
        self.executor = self._executor(threads)
        self._executors: list[Executor] = []
        self._threads: list[threading.Thread] = []
        self._nodes: list[Node] = []
        self._start(self.executor)

    def _executor(self, threads: int) -> Executor:
        if threads == 1:
            return SingleThreadedExecutor(context=self.context)
        return MultiThreadedExecutor(num_threads=threads, context=self.context)

    def _start(self, executor: Executor) -> None:
        thread = threading.Thread(target=self._spin, args=(executor,), daemon=True)
        self._executors.append(executor)
        self._threads.append(thread)
        thread.start()

    def _spin(self, executor: Executor) -> None:
        # ``spin()``, not a loop of timed ``spin_once`` calls: each timed call builds its wait
        # set and timeout guard anew, which slowed a client's service round trips measurably
        # (bench/node_latency.py); ``spin()`` returns when the executor or context shuts down.
        try:
            executor.spin()
        except Exception:  # the context shut down while spinning
            if self.context.ok():
                raise

    def node(self, name: str, **kwargs: Any) -> Node:
        """Create a plain node in this context and spin it."""
        return self.add(rclpy.create_node(name, context=self.context, **kwargs))

    def add(self, node: Node) -> Node:
        """Spin a node made elsewhere (it must belong to this context)."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_apart(self, *nodes: Node, threads: int = 1) -> Executor:
        """Spin ``nodes`` in an executor and thread of their own (destroyed on close)."""
        executor = self._executor(threads)
        for n in nodes:
            self._nodes.append(n)
            executor.add_node(n)
        self._start(executor)
        return executor

    wait_for = staticmethod(wait_until)

    def close(self) -> None:
        """Stop spinning, destroy the nodes, shut the context down."""
        for executor in self._executors:
            executor.shutdown(timeout_sec=1.0)
        for n in self._nodes:
            n.destroy_node()  # type: ignore[no-untyped-call]
        self._nodes.clear()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
        for thread in self._threads:
            thread.join(timeout=2.0)

    def __enter__(self) -> RosContext:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


@dataclass(frozen=True)
class NodeSession:
    """A ``trajset_node`` and its client in one rclpy context of this process.

    Attributes:
        node: the trajset node (``ros.node.TrajsetNode``).
        client: the client driving it.
        extra: further nodes spun beside them (e.g. a bag player's), in the order asked for.
    """

    node: Any
    client: NodeClient
    extra: tuple[Node, ...]


@contextlib.contextmanager
def in_process_node(
    manifest: Path,
    node_name: str,
    client_name: str,
    outputs: Collection[str],
    *,
    depth: int = 50,
    inputs: bool = True,
    extra_nodes: Sequence[str] = (),
) -> Iterator[NodeSession]:
    """Start a ``trajset_node`` on ``manifest`` with a client, spun on a 2-thread executor.

    The demo and ``trajset evaluate --through-node`` run the node this way. The rclpy
    context is the session's own; everything is shut down on exit.

    Args:
        manifest: the manifest (the node's only parameter).
        node_name: the node's name (its topics are ``/<node_name>/...``).
        client_name: the client node's name.
        outputs: the outputs the client subscribes to.
        depth: the client's output queue depth.
        inputs: whether the client publishes the map and track states.
        extra_nodes: names of further plain nodes to spin in the same executor.

    Yields:
        The session.
    """
    with RosContext(threads=2) as ros:
        node = TrajsetNode(
            node_name,
            context=ros.context,
            parameter_overrides=[Parameter("manifest_path", value=str(manifest))],  # type: ignore[no-untyped-call]
        )
        ros.add(node)
        client = NodeClient(
            ros.node(client_name), f"/{node_name}", outputs, depth=depth, inputs=inputs
        )
        extra = tuple(ros.node(n) for n in extra_nodes)
        yield NodeSession(node, client, extra)
