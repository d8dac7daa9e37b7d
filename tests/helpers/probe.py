"""A test's own rclpy node beside a run: the run's services, and the controller's state."""
import time

GONE_S = 2.0        # a server not in the graph this long while a call waits: it has gone [s]


class Probe:
    """An rclpy node of the test's own: the services of the run, and the controller's state."""

    def __init__(self, env):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from xytable_common.qos import STREAM_QOS
        from xytable_contract.topics import CONTROLLER_STATE_TOPIC
        from xytable_msgs.msg import ControllerState
        rclpy.init(domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('live_probe')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.newest = -1
        self._clients = {}               # one client per service: one reply reader each
        self._state = self.node.create_subscription(
            ControllerState, CONTROLLER_STATE_TOPIC, self._on_state, STREAM_QOS)

    def wait_matched(self, timeout=60.0) -> None:
        """Until the controller's state publisher is matched: its messages from then on reach
        this probe (one published before, e.g. sample 0's, may not have)."""
        deadline = time.monotonic() + timeout
        while self._state.get_publisher_count() < 1:
            self.executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, 'no controller/state publisher matched'
        self.spin_for(0.5)

    def _on_state(self, msg) -> None:
        self.newest = max(self.newest, int(msg.sample))

    def call(self, srv_type, name, request, timeout=60.0):
        """One request, once the service is there; its answer, or a failure that says why:
        the server left the graph (GONE_S without it), or no answer within ``timeout``. The
        servers hold an answer until this client's reply reader is theirs to send to
        (xytable_common.reply_gate), so a request is never repeated."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        deadline = time.monotonic() + timeout
        while not client.wait_for_service(timeout_sec=0.1):
            self.executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, f'no service {name}'
        future = client.call_async(request)
        gone_since = None
        while not future.done():
            self.executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            assert now < deadline, f'{name}: no answer within {timeout} s'
            if client.service_is_ready():
                gone_since = None
            elif gone_since is None:
                gone_since = now
            assert gone_since is None or now - gone_since < GONE_S, (
                f'{name}: the server left the graph before it answered')
        return future.result()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait_state(self, sample: int, timeout=60.0) -> None:
        deadline = time.monotonic() + timeout
        while self.newest < sample:
            self.executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, f'controller state {self.newest}, not {sample}'

    def step(self, samples: int):
        from xytable_msgs.srv import Step
        res = self.call(Step, '/xytable_hw_sim/step', Step.Request(samples=samples))
        assert res.success, res.message
        return res

    def trigger(self, name: str):
        from std_srvs.srv import Trigger
        res = self.call(Trigger, f'/xytable_hw_sim/{name}', Trigger.Request())
        assert res.success, res.message
        return res

    def lifecycle(self, transition: str, node: str = '/xytable_hw_sim') -> bool:
        """A lifecycle transition by its label (configure, activate, deactivate, cleanup,
        shutdown), as ``ros2 lifecycle set`` asks it: whether it succeeded."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        req = ChangeState.Request(transition=Transition(label=transition))
        return bool(self.call(ChangeState, f'{node}/change_state', req).success)

    def lifecycle_state(self, node: str = '/xytable_hw_sim') -> str:
        """The node's lifecycle state, as ``ros2 lifecycle get`` asks it."""
        from lifecycle_msgs.srv import GetState
        return self.call(GetState, f'{node}/get_state', GetState.Request()).current_state.label

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        rclpy.shutdown()
