"""The ground-control daemon: video → vision → autonomy → MAVLink in one asyncio lifetime.

:func:`gcs.daemon.service.run_service` is the daemon (``helipad run``);
:mod:`gcs.simflight` starts the bundled SITL beside it (``helipad fly``).
"""
