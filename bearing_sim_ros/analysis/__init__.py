"""Condition-monitoring analysis (ROS-free): envelope, kurtogram, fault bands, damping, streaming."""
