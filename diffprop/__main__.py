import sys

from diffprop.cli import main

sys.exit(main())
