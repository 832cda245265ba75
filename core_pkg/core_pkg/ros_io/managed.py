"""What our managed (lifecycle) nodes share: a configure that reports why it failed, the
``autostart`` bring-up of a plain ``ros2 run``, and cleanup / shutdown undoing configure."""
from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn


class ManagedNode(LifecycleNode):
    """A LifecycleNode whose subclass implements ``_configure()`` (raises on failure) and
    ``_drop()`` (undoes configure; called by cleanup and shutdown)."""

    configure_error = ''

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
