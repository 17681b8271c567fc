import sys

from ftmanip.cli.main import main

sys.exit(main())
