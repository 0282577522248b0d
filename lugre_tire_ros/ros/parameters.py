"""The parameter schema (lugre_tire_ros.params.SCHEMA) on an rclpy node.

`declare_schema` declares every schema entry with a descriptor generated from it (unit, range,
what a change does, for `ros2 param describe`); `add_parameter_callbacks` makes every later
change pass ``params.validate`` as a whole set before it is stored; and
`serve_set_parameters_as_sets` makes a plain ``set_parameters`` request one set as well (rclpy's
service sets the request's parameters one at a time).
Guides: doc/node.md (parameters at run time), doc/parameters.md.
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rcl_interfaces.srv import SetParameters
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterNotDeclaredException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameters

from ..params import LOAD_SHAPE, READ_ONLY, SCHEMA, SPECS, ParameterError, ParamSpec, validate

_TYPES = {
    "float": Parameter.Type.DOUBLE,
    "int": Parameter.Type.INTEGER,
    "str": Parameter.Type.STRING,
    "bool": Parameter.Type.BOOL,
    "float[]": Parameter.Type.DOUBLE_ARRAY,
    "str[]": Parameter.Type.STRING_ARRAY,
}
_INT64 = (-(2**63), 2**63 - 1)


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of one schema entry:
    type, description with unit, range, read-only."""
    # None: "float or float[]" or an axle's override (unset until given), typed by its
    # value (dynamic typing)
    kind = None if spec.fallback else _TYPES.get(spec.kind)
    described = ParameterDescriptor(
        type=(kind or Parameter.Type.NOT_SET).value,
        dynamic_typing=kind is None,
        description=f"{spec.description} [{spec.unit}]" if spec.unit else spec.description,
        read_only=spec.on_change == READ_ONLY,
    )
    constraints = []
    if spec.minimum is not None or spec.maximum is not None:
        if spec.kind == "int":
            low, high = (
                _INT64[0] if spec.minimum is None else int(spec.minimum),
                _INT64[1] if spec.maximum is None else int(spec.maximum),
            )
            described.integer_range = [IntegerRange(from_value=low, to_value=high, step=0)]
        else:
            low, high = (
                -math.inf if spec.minimum is None else float(spec.minimum),
                math.inf if spec.maximum is None else float(spec.maximum),
            )
            described.floating_point_range = [
                FloatingPointRange(from_value=low, to_value=high, step=0.0)
            ]
        constraints.append(
            f"{'each value ' if spec.kind.endswith('[]') else ''}in {spec.range_text}"
        )
    if spec.choices:
        constraints.append(f"one of: {', '.join(spec.choices)}")
    if spec.kind == "float or float[]":
        constraints.append(f"a float, or {spec.length} floats")
    elif spec.length is not None:
        constraints.append(f"exactly {spec.length} values")
    if spec.fallback:
        constraints.append(f"unset: the shared {spec.fallback}")
    if spec.on_change != READ_ONLY:
        constraints.append(f"a change takes effect: {spec.on_change}")
    described.additional_constraints = "; ".join(constraints)
    return described


def declare_schema(node: Node) -> None:
    """Declare every schema parameter at its default, or at the node's override if it has one.

    Raises ParameterError naming the parameter if an override has the wrong type or is
    outside the descriptor's range (rclpy checks both when declaring).
    """
    for spec in SCHEMA:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        try:
            node.declare_parameter(spec.name, default, descriptor(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            # Read the rejected override untyped, to report it in params.validate's words.
            rejected = node.declare_parameter(
                spec.name, descriptor=ParameterDescriptor(dynamic_typing=True)
            )
            spec.check(_plain(rejected.value))
            raise ParameterError(spec.name, str(exc)) from None


def _plain(value: Any) -> Any:
    """rclpy parameter value as params.validate takes it (arrays arrive as array.array or list)."""
    return list(value) if isinstance(value, (array.array, tuple)) else value


def values_from_node(node: Node) -> dict[str, Any]:
    """The schema parameters' current values on the node, unvalidated."""
    return {spec.name: _plain(node.get_parameter(spec.name).value) for spec in SCHEMA}


def _schema_changes(parameters: list[Parameter]) -> dict[str, Any]:
    # use_sim_time and other rclpy-owned parameters are not the schema's business.
    return {p.name: _plain(p.value) for p in parameters if p.name in SPECS}


def add_parameter_callbacks(node: Node, apply: Callable[[dict[str, Any]], None]) -> None:
    """Validate every proposed change as a whole set; after it is stored, call ``apply(changes)``.

    An invalid set is refused with SetParametersResult(successful=False, reason=<the
    ParameterError text>) and nothing is stored. Register after declare_schema: rclpy calls
    these callbacks for each declaration too.
    """

    def check(parameters: list[Parameter]) -> SetParametersResult:
        changes = _schema_changes(parameters)
        if changes:
            try:
                validate(changes, base=values_from_node(node))
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def applied(parameters: list[Parameter]) -> None:
        changes = _schema_changes(parameters)
        if changes:
            apply(changes)

    node.add_on_set_parameters_callback(check)
    node.add_post_set_parameters_callback(applied)


def serve_set_parameters_as_sets(node: Node) -> None:
    """Replace rclpy's ``~/set_parameters`` service by one that applies a request as one set when
    the set is valid, so that coupled changes land whatever their order: from mu_s 0.9, mu_k 0.5,
    [mu_s 0.4, mu_k 0.3] one at a time would refuse mu_s (below mu_k) and apply mu_k. A request
    that is not valid as a set is applied one parameter at a time, as rclpy does, each result
    with its reason, unless it sets a load-shape parameter (params.LOAD_SHAPE): then every result
    is the set's refusal (breakpoints refused and coefficients applied would be a load nobody
    asked for). ``~/set_parameters_atomically`` is unchanged (all or nothing).
    """
    name = f"{node.get_name()}/set_parameters"  # as rclpy's ParameterService names it
    for service in list(node.services):
        if service.service_name == node.resolve_service_name(name):
            node.destroy_service(service)

    def set_parameters(
        request: SetParameters.Request, response: SetParameters.Response
    ) -> SetParameters.Response:
        parameters = [Parameter.from_parameter_msg(p) for p in request.parameters]
        response.results = [_set_atomically(node, parameters)] * len(parameters)
        if (
            len(parameters) > 1
            and not response.results[0].successful
            and not LOAD_SHAPE.intersection(p.name for p in parameters)
        ):
            response.results = [_set_atomically(node, [parameter]) for parameter in parameters]
        return response

    node.create_service(SetParameters, name, set_parameters, qos_profile=qos_profile_parameters)


def _set_atomically(node: Node, parameters: list[Parameter]) -> SetParametersResult:
    try:
        return node.set_parameters_atomically(parameters)
    except ParameterNotDeclaredException as exc:
        return SetParametersResult(successful=False, reason=str(exc))
