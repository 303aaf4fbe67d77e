"""Flights against the bundled SITL: ``helipad fly`` starts ``helipad sitl`` as a separate
process and the daemon (:mod:`gcs.daemon`) beside it, exactly as a user would run them, and
the closed loop's simulated pilot as a pilot source for the daemon.

The SITL orchestration, not the daemon: this package may import ``sim``; ``gcs.daemon``
never does.
"""
