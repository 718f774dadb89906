"""The pure model of the 2-(PUU)2R mechanism: parameters, kinematics, dynamics (no GUI)."""

from ._dynamics import DynamicsTerms as DynamicsTerms
from ._dynamics import actuator_forces as actuator_forces
from ._dynamics import coriolis_matrix as coriolis_matrix
from ._dynamics import dynamics_terms as dynamics_terms
from ._dynamics import forward_dynamics as forward_dynamics
from ._dynamics import gravity_vector as gravity_vector
from ._dynamics import inverse_dynamics as inverse_dynamics
from ._dynamics import mass_matrix as mass_matrix
from ._dynamics import task_force as task_force
from ._kinematics import BODY_NAMES as BODY_NAMES
from ._kinematics import FIRST_U_AXES as FIRST_U_AXES
from ._kinematics import RAIL_DIRECTIONS as RAIL_DIRECTIONS
from ._kinematics import BodyKinematics as BodyKinematics
from ._kinematics import ForwardKinematicsError as ForwardKinematicsError
from ._kinematics import MechanismPoints as MechanismPoints
from ._kinematics import WorkspaceError as WorkspaceError
from ._kinematics import WorkspaceMargins as WorkspaceMargins
from ._kinematics import body_kinematics as body_kinematics
from ._kinematics import body_rows as body_rows
from ._kinematics import forward_kinematics as forward_kinematics
from ._kinematics import hessian as hessian
from ._kinematics import hessian6 as hessian6
from ._kinematics import inverse_kinematics as inverse_kinematics
from ._kinematics import jacobian as jacobian
from ._kinematics import jacobian6 as jacobian6
from ._kinematics import jacobian_dot as jacobian_dot
from ._kinematics import joint_acceleration as joint_acceleration
from ._kinematics import joint_velocity as joint_velocity
from ._kinematics import mechanism_points as mechanism_points
from ._kinematics import task_acceleration as task_acceleration
from ._kinematics import task_to_twist as task_to_twist
from ._kinematics import task_velocity as task_velocity
from ._kinematics import twist_from_joint_rates as twist_from_joint_rates
from ._kinematics import (
    twist_rate_from_joint_accelerations as twist_rate_from_joint_accelerations,
)
from ._kinematics import workspace_margins as workspace_margins
from ._params import MechanismParams as MechanismParams
from ._reach import KinematicsBatch as KinematicsBatch
from ._reach import as_poses as as_poses
from ._reach import describe_status as describe_status
from ._reach import kinematics_batch as kinematics_batch
from ._reach import raise_on_status as raise_on_status
from ._status import ST_CONTROLLER as ST_CONTROLLER
from ._status import ST_DISCRIMINANT as ST_DISCRIMINANT
from ._status import ST_DIVERGED as ST_DIVERGED
from ._status import ST_MEASURED_OUTSIDE as ST_MEASURED_OUTSIDE
from ._status import ST_NONFINITE_FORCE as ST_NONFINITE_FORCE
from ._status import ST_OK as ST_OK
from ._status import ST_SINGULAR as ST_SINGULAR
from ._status import ST_STROKE as ST_STROKE
from ._status import ST_STROKE_LAST as ST_STROKE_LAST
