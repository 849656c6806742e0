"""Missions: reference trajectories from missions/*.yaml, evaluated by the sequencer.

    from offboard.mission import load_mission
    m = load_mission("hold_circle_hold").with_origin(x_init_ned, yaw0)
    ref = m.reference(t)        # t s since tracking started -> offboard.types.Reference
"""

from offboard.mission.loader import bundled_missions, load_mission, parse_mission
from offboard.mission.segments import Sample
from offboard.mission.sequencer import Mission, MissionSpec, SegmentInfo

__all__ = ["Mission", "MissionSpec", "Sample", "SegmentInfo", "bundled_missions",
           "load_mission", "parse_mission"]
