import sys

from mot_bench.cli import main

sys.exit(main())
