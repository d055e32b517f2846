"""Integer values for double parameters, as people type them (``ros2 param set /controller
stiffness "[1500, 1500, 1500, 100, 100, 100]"``, ``-p damping_ratio:=1``): taken as the doubles
they mean instead of refused for their type. Shared by the simulator and the controller node.
"""
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

_DOUBLE, _DOUBLE_ARRAY = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE_ARRAY


def coerce(parameter, declared_type):
    """``parameter`` with an INTEGER turned DOUBLE, an INTEGER_ARRAY (or an empty array of any
    type) turned DOUBLE_ARRAY when ``declared_type`` is the double kind; otherwise unchanged."""
    kind, value = parameter.type_, parameter.value
    if declared_type == _DOUBLE and kind == Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(value))
    if declared_type == _DOUBLE_ARRAY:
        if kind in (Parameter.Type.INTEGER_ARRAY, Parameter.Type.BYTE_ARRAY,
                    Parameter.Type.BOOL_ARRAY, Parameter.Type.STRING_ARRAY) and len(value) == 0:
            return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY, [])
        if kind == Parameter.Type.INTEGER_ARRAY:
            return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
    return parameter


def coerce_all(parameters, declared_types):
    """:func:`coerce` over a list; ``declared_types`` maps names to ParameterType values."""
    return [coerce(p, declared_types[p.name]) if p.name in declared_types else p
            for p in parameters]


def coerce_overrides(node, declared_types):
    """The same for the overrides a node got at start-up (``--ros-args -p``, a params file,
    ``parameter_overrides``) before it declares its parameters. rclpy has no public accessor for
    them: its ``Node._parameter_overrides`` dict is used, and left alone if it is missing."""
    overrides = getattr(node, '_parameter_overrides', None)
    if not isinstance(overrides, dict):
        return
    for name, parameter in list(overrides.items()):
        if name in declared_types and isinstance(parameter, Parameter):
            overrides[name] = coerce(parameter, declared_types[name])
