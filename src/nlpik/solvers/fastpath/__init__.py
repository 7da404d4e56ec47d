"""The compiled fast path: Levenberg–Marquardt on the soft residual, compiled and cached.

Levenberg–Marquardt on the stacked soft residual with the joint limits as an active set, whole
iteration loops generated as C and cached on disk, early exit on a residual certificate of
success, and random restarts (:mod:`.backend`, registered as ``fastpath``).

Modules: :mod:`.goal_rows` (where each goal's rows sit; what the goal kinds say about them
through their hooks), :mod:`.certificate` (the success test the compiled code evaluates, from
each kind's verdict), :mod:`.step` (one
iteration in CasADi symbols), :mod:`.loop` (chunks of iterations with early exit),
:mod:`.cache` (code generation, the C compiler, the disk cache), :mod:`.build` (all of it for one
problem), :mod:`.backend` (the back end).
"""
