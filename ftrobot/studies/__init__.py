"""Studies across arms and configurations, built on the workspace analysis.

Modules:

* :mod:`~ftrobot.studies.k_search`: the configuration of largest K within the
  joint limits (Nelder-Mead, K is not smooth);
* :mod:`~ftrobot.studies.compare`: fault-tolerance profiles of several arms
  side by side;
* :mod:`~ftrobot.studies.tool_offset`: how far a longer tool rescues the
  PA-10-like elbow (Section IV).

This layer imports :mod:`ftrobot.workspace` and below.
"""

from ftrobot.studies.compare import Comparison, compare
from ftrobot.studies.tool_offset import ToolOffsetStudy, tool_offset_study

__all__ = ["Comparison", "ToolOffsetStudy", "compare", "tool_offset_study"]
