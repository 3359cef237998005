"""The rig's ROS parameters: one per model key (its spec as the descriptor: unit, range,
read-only unless it may change on a running rig) and the node's own (scenario, rates, clock),
and the model they give."""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from dualrotor_ros.model import PARAMETER_SPECS, Simulator, load_parameters
from dualrotor_ros.model.parameters import ModelParameters, ParameterSpec, StepSizeWarning

if TYPE_CHECKING:
    from rclpy.node import Node


class Logger(Protocol):
    """What model_from needs of a node's logger (rclpy's is in rclpy.impl)."""

    def warn(self, message: str) -> object: ...


def model_descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    low = '[' if spec.low_inclusive else '('
    text = f'{spec.description} [{spec.unit}], allowed {low}{spec.low:g}, {spec.high:g}]'
    if spec.choices:
        text += ', one of ' + ' or '.join(f'{c:.12g}' for c in spec.choices)
    if not spec.runtime:
        text += '; read-only on a running rig (set it at start)'
    if spec.integer:
        rng = {'integer_range': [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                              step=1)]}
    else:
        rng = {'floating_point_range': [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]}
    return ParameterDescriptor(description=text, read_only=not spec.runtime, **rng)


def node_descriptor(text: str, low: float | None = None, high: float | None = None,
                    read_only: bool = True) -> ParameterDescriptor:
    rng = {}
    if low is not None:
        rng['floating_point_range'] = [FloatingPointRange(from_value=low, to_value=high,
                                                          step=0.0)]
    return ParameterDescriptor(description=text, read_only=read_only, **rng)


@dataclass
class RigSettings:
    """What the rig's parameters said at start."""
    scenario: str
    base: object          # the scenario's ModelParameters
    values: dict          # every model key: its declared value
    rtf: float
    publish_rate: float
    preview_rate: float
    publish_clock: bool
    wait_for_subscribers: bool


def declare_parameters(node: Node) -> RigSettings:
    """Declare every parameter of the rig on `node`; returns their values."""
    scenario = node.declare_parameter('scenario', 'S2', node_descriptor(
        'model scenario of config/scenarios.yaml the parameters start from')).value
    base = load_parameters(scenario)
    values = {}
    for name, spec in PARAMETER_SPECS.items():
        default = int(base[name]) if spec.integer else float(base[name])
        values[name] = node.declare_parameter(name, default, model_descriptor(spec)).value
    rtf = node.declare_parameter('real_time_factor', 1.0, node_descriptor(
        'sim seconds per wall second; 0 runs as fast as possible', 0.0, 1000.0,
        read_only=False)).value
    publish_rate = node.declare_parameter('publish_rate', 50.0, node_descriptor(
        'displacement blocks per sim second [Hz]; must divide the sample rate',
        0.1, 10000.0)).value
    preview_rate = node.declare_parameter('preview_rate', 200.0, node_descriptor(
        'displacement/preview and joint_states rate [Hz]; must divide the sample rate',
        0.1, 100000.0)).value
    publish_clock = node.declare_parameter('publish_clock', True, ParameterDescriptor(
        description='publish /clock after each block (for use_sim_time nodes)')).value
    wait_for_subscribers = node.declare_parameter(
        'wait_for_subscribers', False, ParameterDescriptor(
            description='hold at t = 0 until a subscriber to displacement is matched '
                        '(a recording then starts with the first block)',
            read_only=True)).value
    return RigSettings(scenario, base, values, rtf, publish_rate, preview_rate, publish_clock,
                       wait_for_subscribers)


def model_from(settings: RigSettings,
               logger: Logger) -> tuple[ModelParameters, Simulator]:
    """(parameter set, Simulator): the scenario's set with what the ROS parameters change (as
    `dualrotor simulate --set` does: the same set, in the same order, in rig_info). A step-size
    warning becomes one log line, not a Python warning on stderr."""
    base = settings.base
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', StepSizeWarning)
        params = base.replace({k: v for k, v in settings.values.items() if v != base[k]})
        sim = Simulator(params)
    for item in caught:
        if issubclass(item.category, StepSizeWarning):
            logger.warn(' '.join(str(item.message).split()))
        else:
            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    return params, sim
