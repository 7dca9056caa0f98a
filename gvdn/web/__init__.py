"""A person plays the operator in a web page (docs/design.md §10, `gvdn operator`, docs/operator.md).

``plan`` draws the house as the operator knows it, ``episode`` plays one navigation episode with
a person answering the robot, ``robots`` says who plays the robot (``run_robot``, the one module
that touches training internals, adapts a trained run), ``app`` is the FastAPI server with its
JSON API and page, ``guard`` says whom it takes requests from (its own host names and
origin, small JSON bodies), ``server`` runs it under uvicorn. The log and its replay live in
`gvdn.dialog.operator_log` and `gvdn.dialog.replayed_operator`.
"""
