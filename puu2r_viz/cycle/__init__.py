"""The pick-and-place cycle: its C2 path, the time-optimal timing (TOPP-RA) under the
mechanism's force and slider-speed limits at the carried mass, and the plan's figures.

Pure: numpy, the model and ``toppra`` (imported when planning); no GUI, no simulator.
"""

from ._cycle import G0 as G0
from ._cycle import PHASES as PHASES
from ._cycle import CyclePlan as CyclePlan
from ._cycle import plan_cycle as plan_cycle
from ._path import CycleSpec as CycleSpec
from ._path import PathPiece as PathPiece
from ._path import cycle_legs as cycle_legs
from ._planner import PieceCheck as PieceCheck
from ._planner import PiecePlan as PiecePlan
from ._planner import PlanLimits as PlanLimits
from ._planner import plan_piece as plan_piece
from ._planner import sample_piece as sample_piece
from ._timelaw import TimeLaw as TimeLaw
