"""Exports at the edge of the toolkit: what operators read (a schedule)
and watch (a CZML scene for a Cesium viewer). They read an instance and a
plan; planners never see them."""

from .czml import plan_czml as plan_czml
from .czml import write_czml as write_czml
from .schedule import SCHEDULE_COLUMNS as SCHEDULE_COLUMNS
from .schedule import schedule_rows as schedule_rows
from .schedule import write_schedule as write_schedule

__all__ = ["SCHEDULE_COLUMNS", "plan_czml", "schedule_rows", "write_czml",
           "write_schedule"]
