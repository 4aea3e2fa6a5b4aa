"""Short runs of a user's part for the planning tests (the code paths are the full run's)."""

from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values

#: A short run: courses of about 60 mm at 25 mm/s with a 0.5 s feed ramp. The landing
#: weighs much more in a course this short than in a real one (0.86 mm on the first
#: course of a 60 mm cylinder section, 0.23 mm on the second); the bars of a full run on
#: parts of other shapes are measured by benchmarks/own_parts.py.
SHORT = {
    "trajectory.feed_rate": 0.025,
    "trajectory.feed_ramp": 0.5,
    "scenario.course_end_margin": 0.01,
}


def part_config(stl, **values):
    config = preset("part", controller="pid-nn")
    return with_values(config, {"cell.part.stl": str(stl), **SHORT, **values})
