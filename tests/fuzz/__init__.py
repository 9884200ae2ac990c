"""Seeded fuzzing of the ``quatkit rotate`` and ``quatkit bake`` readers.

Valid files of every format (written by quatkit's own writers, plus any real files given
with ``--real``) are mutated: truncations, byte flips, lying header fields, JSON type
swaps, broken zip members, odd line endings, empty files, directories and bad paths. Each
case runs the CLI and checks its contract: exit status 0 or 2 (never 1, 70, a signal or a
timeout), at most one line on stderr, nothing but the output left in the output folder,
the input unchanged. Run ``python -m tests.fuzz --cases N --seed S``.
"""
