"""afp_drake: hybrid force/position control with online neural compensation for
Automated Fiber Placement (AFP) on a Schunk Powerball LWA 4P, built on Drake.

Reference: Villa-Tiburcio et al., "ANN Enhanced Hybrid Force/Position Controller of
Robot Manipulators for Fiber Placement", Robotics 2024, 13, 105.
"""

from pathlib import Path

__version__ = "0.1.0"

#: Root of the source tree (models/ and data/ live beside the package).
PROJECT_ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = PROJECT_ROOT / "models"
DATA_DIR = PROJECT_ROOT / "data"
