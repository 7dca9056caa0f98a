"""The commands' options: one module per command, ``<name>_args.py``, with ``add_parser(subparsers)``
(see `gvdn.cli`).

A parser module imports argparse, `gvdn.cli.common`'s option helpers and argparse types,
`gvdn.cli.parsers.defaults` (copies of figures whose owners import torch) and light modules
such as `gvdn.experiments.methods`; never a command's body. It names its body by a string,
``set_defaults(run="gvdn.cli.<name>_cmd:run")``, which `gvdn.cli.main` imports after parsing.
"""
