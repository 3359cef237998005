"""foxglove_server: the rig live in Foxglove or Lichtblick, from pip alone (node `foxglove_server`).

    foxglove_server [--ros-args -p port:=8765 -p address:=127.0.0.1 -p topics:="[...]"]

Serves the Foxglove WebSocket protocol (foxglove-sdk). Discovers the rig's topics on the graph
and forwards every message raw: the CDR bytes as DDS delivered them, on a channel with encoding
`cdr` and a `ros2msg` schema built from the installed .msg files (the text the recorder writes
into bags, dualrotor_ros.bag.msgdefs). Works the same for `replay BAG`.

Parameters: port (8765; 0 = any free port, printed), address (127.0.0.1: loopback only; 0.0.0.0
to serve other machines), topics (allow-list; empty = the rig's topics, the vibration node's and
orbit/*), rig_node (whose parameters the Foxglove parameter capability reads and sets, `rig`),
message_backlog_size (per client, messages), discovery_interval_s, drain_interval_s.

Client publish: only std_msgs/msg/Float64 (cdr) on inner/speed_setpoint and outer/speed_setpoint,
published as the client's bytes once they decode; the rig validates the value as always. Any other
client channel is refused (a status message tells the client). Parameters: get/set through the
rig node's standard services (rcl_interfaces); a refusal comes back as a status message carrying
the rig's own reason, and the values returned are the rig's after the set.

A slow client never slows the rig: DDS delivers into this process whatever the clients do, and
each client has a bounded outbox (message_backlog_size) in which the SDK drops the oldest
message. foxglove-sdk 0.30 does not expose drop counts: the SDK's "outbox full" reports (at most
one per 30 s, process-wide) are counted per client on `diagnostics`, with the forwarded counts.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import math
import sys
import threading
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import foxglove
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from foxglove.websocket import Capability, StatusLevel
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.msg import ParameterType as RosType
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from dualrotor_ros import compat
from dualrotor_ros.contract import topics as T
from dualrotor_ros.bag import msgdefs
from dualrotor_ros.nodes.bag_ros import message_class, subscription_qos
from dualrotor_ros.tools.fleet import namespaced_argv
from dualrotor_ros.nodes.intake import Intake
from dualrotor_ros.nodes.lifecycle import run_node
from dualrotor_ros.nodes.node_help import print_help_if_asked

if TYPE_CHECKING:
    from foxglove.websocket import ChannelView, Client, ClientChannel
    from rcl_interfaces.msg import Parameter as RosParameter, ParameterValue
    from rclpy.topic_endpoint_info import TopicEndpointInfo


SERVICE_TIMEOUT_S = 3.0
SETPOINT_TYPES = ('std_msgs/msg/Float64', 'std_msgs/Float64')


# -- rcl_interfaces <-> foxglove parameters ---------------------------------------------------
def to_foxglove(name: str, value_msg: ParameterValue) -> foxglove.Parameter | None:
    """rcl_interfaces/ParameterValue -> foxglove.Parameter (None when the rig has no such)."""
    if value_msg.type == RosType.PARAMETER_NOT_SET:
        return None
    value = parameter_value_to_python(value_msg)
    if value_msg.type == RosType.PARAMETER_DOUBLE:
        return foxglove.Parameter(name, value=float(value), type=foxglove.ParameterType.Float64)
    if value_msg.type == RosType.PARAMETER_DOUBLE_ARRAY:
        return foxglove.Parameter(name, value=[float(v) for v in value],
                                  type=foxglove.ParameterType.Float64Array)
    if value_msg.type == RosType.PARAMETER_BYTE_ARRAY:
        return foxglove.Parameter(name, value=bytes(value),
                                  type=foxglove.ParameterType.ByteArray)
    return foxglove.Parameter(name, value=list(value) if isinstance(value, tuple) else value)


def to_ros(name: str, value: Any, rig_type: int) -> RosParameter:
    """A client's value -> rcl_interfaces/Parameter of the rig's declared type (a whole number
    for a double parameter is a double: JSON does not keep 5.0 apart from 5)."""
    if rig_type == RosType.PARAMETER_DOUBLE and isinstance(value, int) \
            and not isinstance(value, bool):
        value = float(value)
    elif rig_type == RosType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list):
        value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                 for v in value]
    return Parameter(name, value=value).to_parameter_msg()


class Listener:
    """foxglove.websocket.ServerListener: the SDK calls these from its own threads."""

    def __init__(self, server):
        self.server = server

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.server.on_client_subscribe(channel.topic)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        pass

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self.server.on_client_advertise(client, channel)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        self.server.client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        self.server.on_client_message(client, client_channel_id, data)

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[foxglove.Parameter]:
        return self.server.get_rig_parameters(param_names)

    def on_set_parameters(self, client: Client, parameters: list[foxglove.Parameter],
                          request_id: str | None = None) -> list[foxglove.Parameter]:
        return self.server.set_rig_parameters(parameters)

    def on_parameters_subscribe(self, param_names: list[str]) -> None:
        pass

    def on_parameters_unsubscribe(self, param_names: list[str]) -> None:
        pass

    def on_connection_graph_subscribe(self) -> None:
        pass

    def on_connection_graph_unsubscribe(self) -> None:
        pass


class FoxgloveServer(Node):

    def __init__(self):
        super().__init__('foxglove_server')
        port = self.declare_parameter('port', 8765).value
        address = self.declare_parameter('address', '127.0.0.1').value
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY)
        try:
            wanted = self.get_parameter('topics').value
        except ParameterUninitializedException:   # not given: the rig's topics
            wanted = []
        rig_node = self.declare_parameter('rig_node', 'rig').value
        backlog = self.declare_parameter('message_backlog_size', 1024).value
        self.discovery_interval_s = self.declare_parameter('discovery_interval_s', 0.5).value
        drain_interval_s = self.declare_parameter('drain_interval_s', 0.02).value
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise ValueError(f'port must be an integer in [0, 65535], got {port!r}')
        if not (isinstance(backlog, int) and 1 <= backlog <= 1_000_000):
            raise ValueError(f'message_backlog_size must be in [1, 1000000], got {backlog!r}')
        for name, value in (('discovery_interval_s', self.discovery_interval_s),
                            ('drain_interval_s', drain_interval_s)):
            if not (isinstance(value, float) and math.isfinite(value) and 0.001 <= value <= 60):
                raise ValueError(f'{name} must be in [0.001, 60] s, got {value!r}')
        wanted = [t for t in wanted if t]
        try:
            self.wanted = {self.resolve_topic_name(t) for t in wanted} if wanted else None
        except Exception as exc:   # rclpy's several invalid-name errors
            raise ValueError(f'topics: not a valid topic name in {wanted}: {exc}') from exc
        self.default_topics = {self.resolve_topic_name(t) for t in T.TYPES}
        self.orbit_prefix = self.resolve_topic_name(T.ORBIT_NAMESPACE) + '/'

        self.context_fx = foxglove.Context()
        self.channels = {}          # topic -> foxglove Channel
        self.skipped = set()        # topics that cannot be forwarded (logged once)
        self.forwarded = {}         # topic -> messages forwarded
        self.latched = {}           # transient-local topic -> (last bytes, log time)
        self.client_channels = {}   # (client id, client channel id) -> setpoint publisher
        self.refused_channels = 0
        self.refused_messages = 0
        self.malformed_messages = 0
        self.client_published = 0
        self.intake = Intake(self, '_foxglove_intake')

        self.setpoint_pub = {
            self.resolve_topic_name(T.SPEED_SETPOINT[r]): self.create_publisher(
                Float64, T.SPEED_SETPOINT[r], 10) for r in T.ROTORS}
        rig = rig_node if rig_node.startswith('/') else \
            self.get_namespace().rstrip('/') + '/' + rig_node
        self.rig_node = rig
        self.param_clients = {
            'get': self.create_client(GetParameters, f'{rig}/get_parameters'),
            'set': self.create_client(SetParameters, f'{rig}/set_parameters'),
            'list': self.create_client(ListParameters, f'{rig}/list_parameters')}
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, T.DIAGNOSTICS, 10)
        # Changes made elsewhere (ros2 param set, another client) reach subscribed clients too.
        self.intake.subscribe(ParameterEvent, '/parameter_events', self.on_parameter_event,
                              QoSProfile(depth=100))

        try:
            self.slow_log = compat.watch_foxglove_drops()
        except compat.CompatError as exc:
            raise ValueError(str(exc)) from None
        try:
            self.server = foxglove.start_server(
                name='dualrotor_ros', host=address, port=port, context=self.context_fx,
                capabilities=[Capability.ClientPublish, Capability.Parameters],
                supported_encodings=['cdr'], server_listener=Listener(self),
                message_backlog_size=backlog)
        except RuntimeError as exc:
            raise ValueError(f'cannot serve on {address}:{port}: {exc}') from exc
        self.url = f'ws://{address}:{self.server.port}'
        self.get_logger().info(f'Foxglove WebSocket server on {self.url} (Foxglove app: '
                               'Open connection -> Foxglove WebSocket)')
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(drain_interval_s, self.intake.drain, clock=steady)
        self.create_timer(self.discovery_interval_s, self.discover, clock=steady)
        self.create_timer(1.0, self.publish_diagnostics, clock=steady)
        self.discover()

    # -- forwarding --------------------------------------------------------------------------
    def selected(self, topic: str) -> bool:
        if self.wanted is not None:
            return topic in self.wanted
        return topic in self.default_topics or topic.startswith(self.orbit_prefix)

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in self.skipped or not self.selected(topic):
                continue
            publishers = [p for p in self.get_publishers_info_by_topic(topic)
                          if p.node_name != self.get_name() or p.node_namespace
                          != self.get_namespace()]
            if not publishers:
                continue   # nobody (else) publishes yet: wait to learn the offered QoS
            if len(types) != 1:
                self.skip(topic, f'several types {types}')
                continue
            self.forward(topic, types[0], publishers)

    def skip(self, topic: str, why: str) -> None:
        self.skipped.add(topic)
        self.get_logger().warn(f'{topic}: {why}: not forwarded')

    def forward(self, topic: str, type_name: str,
                publishers: Sequence[TopicEndpointInfo]) -> None:
        try:
            msg_type = message_class(type_name)
            schema = msgdefs.schema_text(type_name)
        except (ImportError, msgdefs.MessageDefinitionError) as exc:
            self.skip(topic, str(exc))
            return
        offered = [{'reliability': p.qos_profile.reliability.name.lower(),
                    'durability': p.qos_profile.durability.name.lower()} for p in publishers]
        channel = foxglove.Channel(topic, message_encoding='cdr', context=self.context_fx,
                                   schema=foxglove.Schema(name=msgdefs.full_type_name(type_name),
                                                          encoding='ros2msg',
                                                          data=schema.encode()))
        latched = all(o['durability'] == 'transient_local' for o in offered)
        log = channel.log
        forwarded = self.forwarded
        forwarded[topic] = 0

        def on_message(data, info, latched=latched):
            stamp = info['received_timestamp']
            log(data, log_time=stamp)
            forwarded[topic] += 1
            if latched:
                self.latched[topic] = (data, stamp)

        self.channels[topic] = channel
        self.intake.subscribe(msg_type, topic, on_message, subscription_qos(offered, 1000),
                              raw=True)
        self.get_logger().info(f'forwarding {topic} ({type_name})')

    def on_parameter_event(self, event: ParameterEvent, _info: dict | None = None) -> None:
        if event.node != self.rig_node:
            return
        changed = [to_foxglove(p.name, p.value)
                   for p in list(event.new_parameters) + list(event.changed_parameters)]
        changed = [p for p in changed if p is not None]
        if changed:
            self.server.publish_parameter_values(changed)

    def on_client_subscribe(self, topic: str) -> None:
        """A latched topic's last message again, for the client that just subscribed."""
        last = self.latched.get(topic)
        if last is not None:
            self.channels[topic].log(last[0], log_time=last[1])

    # -- client publish ----------------------------------------------------------------------
    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        topic = channel.topic
        try:
            resolved = self.resolve_topic_name(topic)
        except Exception:   # not a valid ROS name (rclpy raises several error classes)
            resolved = None
        publisher = self.setpoint_pub.get(resolved)
        if publisher is None or channel.encoding != 'cdr' \
                or channel.schema_name not in SETPOINT_TYPES:
            self.refused_channels += 1
            why = (f'refused client channel {topic!r} ({channel.schema_name}, '
                   f'{channel.encoding}): clients may publish only std_msgs/msg/Float64 (cdr) '
                   f'on {" and ".join(sorted(self.setpoint_pub))}')
            self.get_logger().warn(why)
            self.server.publish_status(why, StatusLevel.Warning)
            return
        self.client_channels[(client.id, channel.id)] = publisher
        self.get_logger().info(f'client {client.id} publishes on {resolved}')

    def on_client_message(self, client: Client, client_channel_id: int, data: bytes) -> None:
        publisher = self.client_channels.get((client.id, client_channel_id))
        if publisher is None:
            self.refused_messages += 1
            return
        data = bytes(data)
        try:
            value = deserialize_message(data, Float64).data
        except Exception as exc:   # rclpy raises plain errors on bad CDR
            self.malformed_messages += 1
            self.server.publish_status(f'setpoint message not Float64 CDR ({exc}): dropped',
                                       StatusLevel.Warning)
            return
        publisher.publish(data)
        self.client_published += 1
        self.get_logger().info(f'client {client.id}: {publisher.topic_name} = {value:.6g} rad/s',
                               throttle_duration_sec=1.0)

    # -- parameters ----------------------------------------------------------------------
    def call(self, kind: str, request: Any) -> Any:
        """The rig's parameter service, from an SDK thread (the executor spins elsewhere)."""
        client = self.param_clients[kind]
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
            raise TimeoutError(f'{client.srv_name} is not available')
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(SERVICE_TIMEOUT_S) or future.result() is None:
            client.remove_pending_request(future)
            raise TimeoutError(f'{client.srv_name} did not answer in {SERVICE_TIMEOUT_S:g} s')
        return future.result()

    def rig_values(self, names: Iterable[str]) -> list[ParameterValue]:
        return self.call('get', GetParameters.Request(names=list(names))).values

    def get_rig_parameters(self, names: Sequence[str]) -> list[foxglove.Parameter]:
        try:
            if not names:
                names = self.call('list', ListParameters.Request()).result.names
            values = self.rig_values(names)
        except TimeoutError as exc:
            self.server.publish_status(f'rig parameters: {exc}', StatusLevel.Error)
            return []
        out = [to_foxglove(n, v) for n, v in zip(names, values)]
        return [p for p in out if p is not None]

    def set_rig_parameters(self, parameters: Sequence[foxglove.Parameter]
                           ) -> list[foxglove.Parameter]:
        names = [p.name for p in parameters]
        try:
            current = dict(zip(names, self.rig_values(names)))
            request, asked = SetParameters.Request(), []
            for p in parameters:
                rig_type = current[p.name].type
                if rig_type == RosType.PARAMETER_NOT_SET:
                    self.server.publish_status(f'{p.name}: the rig has no such parameter',
                                               StatusLevel.Error)
                    continue
                try:
                    request.parameters.append(to_ros(p.name, p.get_value(), rig_type))
                    asked.append(p.name)
                except (TypeError, ValueError) as exc:
                    self.server.publish_status(f'{p.name}: {exc}', StatusLevel.Error)
            if asked:
                results = self.call('set', request).results
                for name, result in zip(asked, results):
                    if not result.successful:
                        self.server.publish_status(f'{name}: refused by {self.rig_node}: '
                                                   f'{result.reason}', StatusLevel.Error)
                        self.get_logger().warn(f'{name}: refused by the rig: {result.reason}')
            after = self.rig_values(names)
        except TimeoutError as exc:
            self.server.publish_status(f'rig parameters: {exc}', StatusLevel.Error)
            return []
        out = [to_foxglove(n, v) for n, v in zip(names, after)]
        return [p for p in out if p is not None]

    # -- status ----------------------------------------------------------------------------
    def status(self) -> DiagnosticStatus:
        slow = dict(self.slow_log.reports)
        values = [KeyValue(key='url', value=self.url),
                  KeyValue(key='channels', value=str(len(self.channels))),
                  KeyValue(key='refused_client_channels', value=str(self.refused_channels)),
                  KeyValue(key='refused_client_messages', value=str(self.refused_messages)),
                  KeyValue(key='malformed_client_messages', value=str(self.malformed_messages)),
                  KeyValue(key='client_setpoints_published', value=str(self.client_published)),
                  KeyValue(key='slow_client_outbox_full_reports',
                           value=str(sum(slow.values())))]
        values += [KeyValue(key=f'slow client {addr}', value=f'{n} outbox-full report(s): '
                            'oldest messages dropped for this client only')
                   for addr, n in sorted(slow.items())]
        values += [KeyValue(key=f'{topic} forwarded', value=str(n))
                   for topic, n in sorted(self.forwarded.items())]
        level = DiagnosticStatus.WARN if slow else DiagnosticStatus.OK
        message = (f'forwarding {len(self.channels)} topics on {self.url}'
                   + (f'; {len(slow)} slow client(s) lost messages' if slow else ''))
        return DiagnosticStatus(level=level, name=self.get_fully_qualified_name(),
                                message=message, hardware_id='', values=values)

    def publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)

    def close(self) -> None:
        self.server.stop()
        compat.unwatch_foxglove_drops(self.slow_log)
        self.intake.destroy()


def print_url(node: FoxgloveServer, stop: threading.Event) -> None:
    print(f'foxglove_server: {node.url}', flush=True)


def main(args: Sequence[str] | None = None) -> int:
    argv = namespaced_argv(args, 'foxglove_server')   # --namespace NS: that rig and NS/clock
    if print_help_if_asked(argv, __doc__):
        return 0
    # The shared life cycle: bad --params-file / ROS arguments and bad settings are one line;
    # at stop the WebSocket server stops (close) before the node goes.
    return run_node('foxglove_server', FoxgloveServer, argv, errors=(ValueError,),
                    on_start=print_url)


if __name__ == '__main__':
    sys.exit(main())
