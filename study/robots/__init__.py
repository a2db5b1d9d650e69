"""Robot partners. Every robot implements ``study.robots.base.Robot``."""
