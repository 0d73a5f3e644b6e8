"""The robot: an MJCF plus a robot YAML (its joint map), by name, path or menagerie:NAME.

Every position actuator drives one hinge joint; the actuator order is the joint
order of every array gaitevo makes. :mod:`gaitevo.robot.spec` reads robots,
:mod:`gaitevo.robot.model` compiles them with gaitevo's physics settings; one
folder per built-in robot (``qrio/``, ``op3/``) holds its ``robot.yaml``.
"""

from gaitevo.robot.model import PhysicsConfig, load_model, resolve_solver, touch_sensors
from gaitevo.robot.spec import RobotSpec, builtin, load_robot, resolve_robot

__all__ = ["PhysicsConfig", "RobotSpec", "builtin", "load_model", "load_robot", "resolve_robot",
           "resolve_solver", "touch_sensors"]
