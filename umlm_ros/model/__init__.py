"""Pure-numpy model of the UMLM: parameters, closed-loop kinematics, errors.

No ROS, no MuJoCo (test/test_layering.py keeps it so). The vehicle-arm planner (Sec. 3) is
:class:`VehicleArmPlanner`. Typical notebook use::

    from umlm_ros.model import UMLMKinematics, load_parameters
    kin = UMLMKinematics(load_parameters())           # config/umlm.yaml, group B
    pose = kin.arm.solve_lifting(np.radians([60, 120, 150]))
    state = kin.grasp(np.radians(140), float(pose.theta0[-1]))

All quantities are SI (m, rad, N, N*m); docs/model.md lists the equations as implemented.
"""

from umlm_ros.model.arm import (
    ArmAccelerations,
    ArmKinematics,
    ArmPose,
    ArmRates,
    GraspEnd,
    GraspReach,
    Topology,
    arm_direction,
)
from umlm_ros.model.errors import (
    KinematicsError,
    ModelError,
    OutOfReachError,
    ParameterError,
    PlanningError,
    UnreachableTargetError,
)
from umlm_ros.model.grasp import ConvexObject, grasp_depth
from umlm_ros.model.gripper import (
    FingerKinematics,
    FingerLinkage,
    GripperInputKinematics,
    GripperInputRates,
    GripperInputState,
    link_direction,
)
from umlm_ros.model.kinematics import CycleSweep, GraspState, UMLMKinematics, loading_cycle_sweep
from umlm_ros.model.parameters import (
    ArmGeometry,
    Dynamics,
    FingerGeometry,
    GripperGroup,
    GripperInput,
    TestObjects,
    UMLMParameters,
    VehicleMounting,
    load_parameters,
    parameters_from_dict,
)
from umlm_ros.model.planner import Plan, VehicleArmPlanner

__all__ = [
    "ArmAccelerations",
    "ArmGeometry",
    "ArmKinematics",
    "ArmPose",
    "ArmRates",
    "ConvexObject",
    "CycleSweep",
    "Dynamics",
    "FingerGeometry",
    "FingerKinematics",
    "FingerLinkage",
    "GraspEnd",
    "GraspReach",
    "GraspState",
    "GripperGroup",
    "GripperInput",
    "GripperInputKinematics",
    "GripperInputRates",
    "GripperInputState",
    "KinematicsError",
    "ModelError",
    "OutOfReachError",
    "ParameterError",
    "Plan",
    "PlanningError",
    "TestObjects",
    "Topology",
    "UMLMKinematics",
    "UMLMParameters",
    "UnreachableTargetError",
    "VehicleArmPlanner",
    "VehicleMounting",
    "arm_direction",
    "grasp_depth",
    "link_direction",
    "load_parameters",
    "loading_cycle_sweep",
    "parameters_from_dict",
]
