"""Sub-commands of the ``helipad`` CLI."""
