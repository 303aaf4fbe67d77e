"""The SITL process: the autopilot personality and cameras on real sockets.

Only this sub-package of ``sim`` touches sockets, clocks and tasks.
"""
