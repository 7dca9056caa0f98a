"""``gvdn data``'s actions and options; the commands are `gvdn.cli.data_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import int_in

DEFAULT_JOBS = 8
"""parallel fetches: the files are small, so a download is bound by round trips"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser("data", help="manage the house data", description="Manage the house data.")
    data_sub = p.add_subparsers(dest="data_command", metavar="ACTION", required=True)
    d = data_sub.add_parser(
        "download",
        help="download the public files of the houses (sha256-verified, atomic)",
        description="Download the public files of the houses from their source repositories "
        "(addresses and sha256 in the packaged manifest) into the data directory.",
    )
    which = d.add_mutually_exclusive_group()
    which.add_argument("--house", dest="houses", action="append", metavar="NAME",
                       help="house-I, house-II or a scan id, repeatable (default: the paper's "
                       "two houses)")
    which.add_argument("--all", action="store_true",
                       help="every file of the manifest: all 90 Matterport3D scans "
                       "(10,667 files, 51 MB)")
    d.add_argument("--dest", metavar="DIR",
                   help="where to put the files (default: the user cache directory)")
    d.add_argument("--mirror", metavar="URL",
                   help="fetch from a mirror serving the data-directory layout instead")
    d.add_argument("--jobs", type=int_in(1, 256), default=DEFAULT_JOBS, metavar="N",
                   help=f"files fetched at once (default {DEFAULT_JOBS})")
    d.set_defaults(run="gvdn.cli.data_cmd:run_download")
    w = data_sub.add_parser("where", help="print the data directory in use",
                            description="Print the data directory that would be used.")
    w.add_argument("--data-dir", metavar="DIR")
    w.set_defaults(run="gvdn.cli.data_cmd:run_where")
