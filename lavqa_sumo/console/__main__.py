import sys

from lavqa_sumo.console.app import main

sys.exit(main())
