"""Subscriptions taken in batches instead of one executor wake-up per message.

An rclpy executor wake-up per message costs more Python than handling the message (the rig's
keyphasors alone come at a few hundred per second). An Intake holds its subscriptions on a node
that no executor waits on, and `drain()` (called from a timer or a loop, every few tens of ms)
takes everything queued and hands it to the callbacks. DDS stamps the receive time, so
batching does not move it.
Takes through compat.drain_serialized (rclpy's private take, as the recorder does).

`destroy()` may come from another thread than `drain()` (the life cycle's shutdown while the
executor runs the drain timer): both take one lock, so a drain never touches a subscription
being destroyed, and after destroy() drain() and subscribe() do nothing.
"""
from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from dualrotor_ros import compat


class Intake:

    def __init__(self, owner, name):
        self.node = Node(name, namespace=owner.get_namespace(), context=owner.context)
        self.subscriptions = []    # [subscription, raw, callback]
        # Re-entrant: a callback may subscribe (a topic discovered while draining).
        self.lock = threading.RLock()
        self.closed = False

    def subscribe(self, msg_type: type, topic: str, callback: Callable[[Any, dict], object],
                  qos: QoSProfile | int, raw: bool = False) -> Subscription | None:
        """callback(msg, info) for raw=False, callback(bytes, info) for raw=True; None once
        destroyed."""
        with self.lock:
            if self.closed:
                return None
            sub = self.node.create_subscription(msg_type, topic, lambda *_: None, qos, raw=raw)
            self.subscriptions.append((sub, raw, callback))
        return sub

    def drain(self) -> int:
        """Deliver every queued message; returns how many (0 once destroyed)."""
        count = 0
        with self.lock:
            if self.closed:
                return 0
            for sub, raw, callback in list(self.subscriptions):
                for taken in compat.drain_serialized(sub, raw=raw):
                    callback(*taken)
                    count += 1
        return count

    def destroy(self) -> None:
        """Destroy the subscriptions, after a drain in progress has finished."""
        with self.lock:
            if self.closed:
                return
            self.closed = True
            self.subscriptions = []
            self.node.destroy_node()
