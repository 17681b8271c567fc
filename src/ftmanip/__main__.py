"""``python -m ftmanip``: the command line of ftmanip.cli.main.

multiprocessing does not re-import a package's ``__main__`` in the processes it spawns (the local
sweep's Dask workers), so this module names ftmanip.cli.main as the main module: a spawned worker
imports it first, and its first lines keep the terminal's stop signals from the worker."""

import importlib.util
import sys

sys.modules["__main__"].__spec__ = importlib.util.find_spec("ftmanip.cli.main")

from ftmanip.cli.main import main  # noqa: E402

sys.exit(main())
