"""puu2r-viz: interactive 3-D visualizer and simulator of the 2-(PUU)2R hybrid mechanism.

Layers: ``model`` (parameters, kinematics, dynamics; pure numpy/numba), ``control``
(controllers), ``sim`` (trajectories, disturbances, the simulator), ``experiments``
(the paper's runs, cost), ``app`` (the viser browser app) and ``cli``.
The model's public names are re-exported here.
"""

__version__ = "0.1.0"

from .model._dynamics import DynamicsTerms as DynamicsTerms
from .model._dynamics import actuator_forces as actuator_forces
from .model._dynamics import coriolis_matrix as coriolis_matrix
from .model._dynamics import dynamics_terms as dynamics_terms
from .model._dynamics import forward_dynamics as forward_dynamics
from .model._dynamics import gravity_vector as gravity_vector
from .model._dynamics import inverse_dynamics as inverse_dynamics
from .model._dynamics import mass_matrix as mass_matrix
from .model._dynamics import task_force as task_force
from .model._kinematics import BODY_NAMES as BODY_NAMES
from .model._kinematics import FIRST_U_AXES as FIRST_U_AXES
from .model._kinematics import RAIL_DIRECTIONS as RAIL_DIRECTIONS
from .model._kinematics import BodyKinematics as BodyKinematics
from .model._kinematics import ForwardKinematicsError as ForwardKinematicsError
from .model._kinematics import MechanismPoints as MechanismPoints
from .model._kinematics import WorkspaceError as WorkspaceError
from .model._kinematics import WorkspaceMargins as WorkspaceMargins
from .model._kinematics import body_kinematics as body_kinematics
from .model._kinematics import body_rows as body_rows
from .model._kinematics import forward_kinematics as forward_kinematics
from .model._kinematics import hessian as hessian
from .model._kinematics import hessian6 as hessian6
from .model._kinematics import inverse_kinematics as inverse_kinematics
from .model._kinematics import jacobian as jacobian
from .model._kinematics import jacobian6 as jacobian6
from .model._kinematics import jacobian_dot as jacobian_dot
from .model._kinematics import joint_acceleration as joint_acceleration
from .model._kinematics import joint_velocity as joint_velocity
from .model._kinematics import mechanism_points as mechanism_points
from .model._kinematics import task_acceleration as task_acceleration
from .model._kinematics import task_to_twist as task_to_twist
from .model._kinematics import task_velocity as task_velocity
from .model._kinematics import twist_from_joint_rates as twist_from_joint_rates
from .model._kinematics import (
    twist_rate_from_joint_accelerations as twist_rate_from_joint_accelerations,
)
from .model._kinematics import workspace_margins as workspace_margins
from .model._params import MechanismParams as MechanismParams
