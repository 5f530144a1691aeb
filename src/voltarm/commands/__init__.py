"""Sub-commands of ``voltarm`` that live in their own modules (each: ``add_parser``, ``run``)."""
