"""The command-line tools: ``dualrotor`` and its subcommands' shared argument types, the offline
simulator, the kernel benchmark and the fleet launcher.
"""
