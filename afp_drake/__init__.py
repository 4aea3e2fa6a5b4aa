"""afp_drake: hybrid force/position control with online neural compensation for
Automated Fiber Placement (AFP) on a Schunk Powerball LWA 4P, built on Drake.

The package follows the pipeline, one subpackage a stage, each importing only the
stages before it:

    paths → cell → planning → controllers → sim → studies → cli

The public API (the names below) is what notebooks and scripts use::

    from afp_drake import AfpSimulation, preset

    sim = AfpSimulation(preset("II", test=3, controller="pid-nn"))
    summary = sim.run()

Reference: Villa-Tiburcio et al., "ANN Enhanced Hybrid Force/Position Controller of
Robot Manipulators for Fiber Placement", Robotics 2024, 13, 105.
"""

from importlib import import_module
from pathlib import Path

__version__ = "0.1.0"

#: Root of the source tree (models/ and data/ live beside the package).
PROJECT_ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = PROJECT_ROOT / "models"
DATA_DIR = PROJECT_ROOT / "data"

# Public name → module that defines it. Imported on first use, so that `import afp_drake`
# (and the CLI's start) does not load Drake.
_PUBLIC = {
    "SimulationConfig": "afp_drake.sim.config",
    "preset": "afp_drake.sim.presets",
    "load_config": "afp_drake.sim.resolve",
    "save_config": "afp_drake.sim.config_io",
    "AfpHandles": "afp_drake.sim.diagram",
    "build_afp_diagram": "afp_drake.sim.diagram",
    "set_initial_state": "afp_drake.sim.diagram",
    "AfpSimulation": "afp_drake.sim.simulation",
    "plan_courses": "afp_drake.paths.toolpaths",
    "sweep": "afp_drake.studies.sweep",
    "robustness": "afp_drake.studies.robustness",
    "commission": "afp_drake.sim.commission",
    "resolve_config": "afp_drake.sim.resolve",
    "AfpInputError": "afp_drake.errors",
}

__all__ = sorted(_PUBLIC) + ["DATA_DIR", "MODELS_DIR", "PROJECT_ROOT", "__version__"]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'afp_drake' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
