"""What our managed (lifecycle) nodes share: a configure that reports why it failed, the
``autostart`` bring-up of a plain ``ros2 run``, cleanup / shutdown undoing configure, and the
entities configure makes (``owned_*``), each destroyed the way it was made (``release_owned``),
and, for a node spun by the SingleThreadedExecutor, publishers and subscriptions without QoS event
handlers (``qos_event_handlers``)."""
from __future__ import annotations

from typing import Callable

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn


class ManagedNode(LifecycleNode):
    """A LifecycleNode whose subclass implements ``_configure()`` (raises on failure) and
    ``_drop()`` (undoes configure; called by cleanup and shutdown)."""

    configure_error = ''
    _owned: list = []          # (entity, destroy) made by configure, newest last
    # rclpy gives every publisher and subscription two QoS event handlers (the incompatible QoS
    # and type warnings) unless told otherwise; the SingleThreadedExecutor adds each to its wait
    # set in Python at every wake-up (a node of 9 subscriptions and 7 publishers: 34 of them,
    # 220 instead of 74 us of CPU per wake-up, measured). False: none, for a node that runs on
    # that executor at step rate (the planner); the EventsExecutor keeps them in C++ for free.
    qos_event_handlers = True

    def create_publisher(self, *args, event_callbacks=None, **kwargs):
        if event_callbacks is None and not self.qos_event_handlers:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(*args, event_callbacks=event_callbacks, **kwargs)

    def create_subscription(self, *args, event_callbacks=None, **kwargs):
        if event_callbacks is None and not self.qos_event_handlers:
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(*args, event_callbacks=event_callbacks, **kwargs)

    def own(self, entity, destroy: Callable[[], None]):
        """Keep `entity` until ``release_owned`` calls `destroy` (e.g. an action server)."""
        self._owned = self._owned + [(entity, destroy)]
        return entity

    def _made(self, create, destroy, *args, **kwargs):
        entity = create(*args, **kwargs)
        return self.own(entity, lambda: destroy(entity))

    def owned_publisher(self, *args, **kwargs):
        return self._made(self.create_publisher, self.destroy_publisher, *args, **kwargs)

    def owned_subscription(self, *args, **kwargs):
        return self._made(self.create_subscription, self.destroy_subscription, *args, **kwargs)

    def owned_timer(self, *args, **kwargs):
        return self._made(self.create_timer, self.destroy_timer, *args, **kwargs)

    def owned_service(self, *args, **kwargs):
        return self._made(self.create_service, self.destroy_service, *args, **kwargs)

    def owned_client(self, *args, **kwargs):
        return self._made(self.create_client, self.destroy_client, *args, **kwargs)

    def release_owned(self) -> None:
        """Destroy what configure made, newest first."""
        owned, self._owned = self._owned, []
        for _entity, destroy in reversed(owned):
            destroy()

    def autostart(self) -> None:
        """Configure and activate now, without a lifecycle manager. A configure that fails at
        start is a start-up error: ValueError, one ``[FATAL]`` line, exit 1 (node_main)."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise ValueError(f'configure failed: {self.configure_error}')
        self.trigger_activate()

    def on_configure(self, state) -> TransitionCallbackReturn:
        """A failure is logged with its reason and leaves the node unconfigured."""
        try:
            self._configure()
        except Exception as exc:  # noqa: BLE001 - reported, the transition fails
            self.release_owned()             # what the failed configure made so far
            self.configure_error = str(exc)
            self.get_logger().error(f'configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._drop()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self._drop()
        return TransitionCallbackReturn.SUCCESS

    def _configure(self) -> None:
        raise NotImplementedError

    def _drop(self) -> None:
        raise NotImplementedError
