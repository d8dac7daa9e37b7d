"""The hardware slot as a managed (lifecycle) node: the emulator and the driver share it.

ROS 2 hardware drivers, and ros2_control's hardware components, are managed nodes; so are
these (``rclpy.lifecycle``)::

    unconfigured --configure--> inactive --activate--> active
         ^                        |  ^                   |
         +-------cleanup----------+  +----deactivate-----+
    (any) --shutdown--> finalized (zero current; the process exits)

- configure: the parameters (declared at construction, read-only) are checked together, the
  core is built and the topics, services and timers are created; the driver opens its port and
  hears the board's HELLO;
- activate: the amplifiers are enabled; sampling starts when the graph is ready. After a
  latched fault (watchdog, end stop, intruder), deactivate -> activate is the reset: the
  commander handshake again (refused while someone beside the commander publishes
  setpoints), the fault cleared, a new segment of the run from the next sample;
- deactivate: zero current, the sample clock stopped; whatever was published stays (the bag
  keeps everything);
- cleanup: everything configure created is destroyed; shutdown: as on every way out (zero
  current), and the process ends.

``autostart`` (a parameter, default true) has the node configure and activate itself at
start-up, so ``ros2 run`` and ``./xytable run`` need no manager; the launch file starts it
with ``autostart:=false`` and drives the transitions as a LifecycleNode. A transition that
fails says why in the log (the ChangeState answer is a bare bool) and in the diagnostics key
``lifecycle_refused``.
"""
from __future__ import annotations

import traceback
from typing import Callable

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.publisher import Publisher
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from xytable_common.node_utils import ConfigError


class TransitionRefused(Exception):
    """A lifecycle transition the hardware refuses now; the message says why and the fix."""


class ManagedHardware(LifecycleNode):
    """Base of the hardware nodes: the transitions call ``configure_hw``, ``activate_hw``,
    ``deactivate_hw``, ``cleanup_hw`` and ``shutdown_hw`` of the subclass, each returning what
    it did (a str) or raising :class:`ConfigError` / :class:`TransitionRefused`."""

    def __init__(self, node_name: str) -> None:
        super().__init__(node_name)
        self.lifecycle_refused = ''           # why the last transition failed ('' if it did not)
        self.finalized = False                # shut down: the process may exit
        self._owned: list = []                # what configure created (cleanup destroys it)

    # ------------------------------------------------------------------------- helpers
    @property
    def lifecycle_state(self) -> str:
        """'unconfigured' | 'inactive' | 'active' | 'finalized' (or a transition state)."""
        return self._state_machine.current_state[1]

    def own(self, entity):
        """Register an entity created by configure (destroyed by cleanup); returns it."""
        self._owned.append(entity)
        return entity

    def _destroy_entities(self) -> None:
        for entity in reversed(self._owned):
            if isinstance(entity, Subscription):
                self.destroy_subscription(entity)
            elif isinstance(entity, Publisher):
                self.destroy_publisher(entity)
            elif isinstance(entity, Service):
                self.destroy_service(entity)
            elif isinstance(entity, Timer):
                self.destroy_timer(entity)
        self._owned.clear()

    def autostart(self) -> None:
        """configure, then activate (the ``autostart`` parameter); a failure is a
        :class:`ConfigError` (one line, exit code 2, before anything moves)."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise ConfigError(self.lifecycle_refused or f'{self.get_name()}: configure failed')
        if self.trigger_activate() != TransitionCallbackReturn.SUCCESS:
            raise ConfigError(self.lifecycle_refused or f'{self.get_name()}: activate failed')

    def _transition(self, what: str, action: Callable[[], str]) -> TransitionCallbackReturn:
        try:
            said = action()
        except (ConfigError, TransitionRefused) as exc:
            self.lifecycle_refused = f'{what} refused: {exc}'
            self.get_logger().error(self.lifecycle_refused)
            self.on_refused()
            return TransitionCallbackReturn.FAILURE
        except Exception:  # noqa: BLE001 - rclpy would swallow it silently
            self.lifecycle_refused = f'{what} failed: {traceback.format_exc().strip()}'
            self.get_logger().error(self.lifecycle_refused)
            return TransitionCallbackReturn.ERROR
        self.lifecycle_refused = ''
        self.get_logger().info(f'{what}: {said}')
        return TransitionCallbackReturn.SUCCESS

    def on_refused(self) -> None:
        """A transition was refused: once configured, /diagnostics says so at once
        (``lifecycle_refused``; the subclass's ``_publish_diagnostics``)."""
        if self._owned:
            self._publish_diagnostics()

    # ---------------------------------------------------------------- the transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = self._transition('configure', self.configure_hw)
        if ret != TransitionCallbackReturn.SUCCESS:
            self._transition('clean-up after a failed configure', self.cleanup_hw)
            self.destroy_owned()
        return ret

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition('activate', self.activate_hw)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition('deactivate', self.deactivate_hw)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = self._transition('cleanup', self.cleanup_hw)
        self.destroy_owned()
        return ret

    def destroy_owned(self) -> None:
        """Everything configure created, the sample path's subscriptions with it."""
        hot = getattr(self, 'hot_path', None)
        if hot is not None:
            hot.clear()
        self._destroy_entities()

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = self._transition('shutdown', self.shutdown_hw)
        self.finalized = True
        return ret

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        # a transition raised: zero current, everything destroyed, back to unconfigured
        self._transition('error processing', self.shutdown_hw)
        self._transition('error processing', self.cleanup_hw)
        self.destroy_owned()
        return TransitionCallbackReturn.SUCCESS

    # ------------------------------------------------------------ for the subclass
    def configure_hw(self) -> str:
        raise NotImplementedError

    def activate_hw(self) -> str:
        raise NotImplementedError

    def deactivate_hw(self) -> str:
        raise NotImplementedError

    def cleanup_hw(self) -> str:
        raise NotImplementedError

    def shutdown_hw(self) -> str:
        """Zero current, as on every way out (the subclass's ``safe_stop``)."""
        self.safe_stop()
        return 'zero current'

    def _publish_diagnostics(self) -> None:
        raise NotImplementedError

    def safe_stop(self) -> None:
        raise NotImplementedError
