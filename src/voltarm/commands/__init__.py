"""The sub-commands of ``voltarm``, one module each: ``add_parser(sub)`` registers it on the
parser of :func:`voltarm.cli.build_parser`, ``run(args)`` does it and returns the exit status.
Every module imports at its top only what the parser needs; the rest is imported by ``run``, so
that ``voltarm --help`` imports no heavy library."""
