"""Launcher of `ptsim export` (engine/cli/export_command.cpp runs it with /usr/bin/python3):
the package ptsim beside this file, readers only (no extension module needed)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ptsim.export import main  # noqa: E402

sys.exit(main())
