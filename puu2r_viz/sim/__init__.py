"""Simulation: trajectories, disturbances, the plant step and the simulator that owns time."""

from ._cycle import PickPlaceCycle as PickPlaceCycle
from ._cycle import pick_place_cycle as pick_place_cycle
from ._disturbance import Disturbance as Disturbance
from ._disturbance import DisturbanceConfig as DisturbanceConfig
from ._disturbance import paper_disturbance as paper_disturbance
from ._simulator import HISTORY_FIELDS as HISTORY_FIELDS
from ._simulator import History as History
from ._simulator import PlantConfig as PlantConfig
from ._simulator import RunResult as RunResult
from ._simulator import SimConfig as SimConfig
from ._simulator import Simulator as Simulator
from ._stops import StopReason as StopReason
from ._trajectory import TRAJECTORIES as TRAJECTORIES
from ._trajectory import TRAJECTORY_NAMES as TRAJECTORY_NAMES
from ._trajectory import Circle as Circle
from ._trajectory import Hold as Hold
from ._trajectory import Trajectory as Trajectory
from ._trajectory import TrajectoryEntry as TrajectoryEntry
from ._trajectory import Waypoints as Waypoints
from ._trajectory import check_trajectory as check_trajectory
from ._trajectory import experiment1 as experiment1
from ._trajectory import experiment2 as experiment2
from ._trajectory import named_trajectory as named_trajectory
from ._trajectory import pick_and_place as pick_and_place
from ._trajectory import point_to_point as point_to_point
from ._trajectory import register_trajectory as register_trajectory
