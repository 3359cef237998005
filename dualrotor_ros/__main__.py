"""``python -m dualrotor_ros ...`` is the ``dualrotor`` command."""
import sys

from dualrotor_ros.tools.cli import main

sys.exit(main())
