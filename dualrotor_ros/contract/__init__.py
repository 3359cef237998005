"""The rig's contract with its users: topic names and QoS (``topics``), what is published for a
block (``streams``), and the units (``units``). No ROS import.
"""
