"""Compiled code: CasADi Functions generated as C, built, cached on disk and called cheaply.

One package owns building and loading:

- :mod:`.buffered`: the allocation-free call path (``Function.buffer()`` bound to numpy arrays);
- :mod:`.cache`: the disk cache — where it is (never a folder other users can write), artefact
  keys, write-then-rename, checksums, listing and clearing (``nlpik cache``);
- :mod:`.build`: code generation and the C compiler, in the foreground;
- :mod:`.background` and :mod:`.worker`: builds in a builder process beside the solves, one per
  artefact across processes, ended with the process that started them.
"""
