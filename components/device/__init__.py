"""Assistive device: a knee-hip exoskeleton (drives and controller) as FMUs next to the body."""
