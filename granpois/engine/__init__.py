"""The numba event-driven engine.

Modules by role: `codes` (integer codes and array columns), `roots` (stable event-time roots),
`calendar` (the priority queue), `cells` (cell lists), `predict` ("when is the next event?"),
`collide` ("run it": the pair, wall and TC rules), `loop` (the event loop `advance`).
Importing this package compiles nothing; the first call does (or loads numba's cache).
"""
