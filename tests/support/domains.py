"""ROS domain ids of the tests and benchmarks, in one place.

Each module that starts ROS processes owns the ids listed here, one per process group that must
not hear another (tests may run side by side with a benchmark or a user's rig on domain 0):

    from support.domains import DOMAINS
    DOMAIN = DOMAINS['test_rig_stream'][0]

A new ROS test takes the next free ids and adds its line; tests/package/test_domains.py checks
that no id is owned twice and that no module uses a literal id that another one owns. Ids stay
within 0-101 where possible (ROS 2's port mapping: higher ids reach the ephemeral port range) except
where a helper was given a block above it.
"""

DOMAINS = {
    'test_bag_bad_input': (44,),
    'test_recorder': (45, 46, 47, 48, 51),      # SIGTERM, SIGINT, SIGKILL, unwritable, split
    'test_replay': (49, 50, 160, 161),           # --clock, --rate/--start-offset, --loop,
                                                 # --topics
    'bench_recorder': (60,),
    'test_rig_stream': (70,),
    'test_rig_control': (71,),
    'test_rig_divergence': (72,),
    'test_rig_tools': (74, 150),                # DOMAIN, HOG_DOMAIN
    'test_rig_run': (75,),
    'bench_rig': (89,),
    'bench_start': (95,),
    'test_recorder_live_rig': (90,),
    'test_simulate_vs_live': (91,),
    'test_bag_compat': (100,),
    'test_rosbag2_replay': (101, 102, 103, 104),  # talker, wbag, signals, errors
    'test_foxglove_server': (110,),
    'test_foxglove_replay': (111,),
    'test_vibration_monitor': (112,),
    'test_foxglove_bad_input': (114,),
    'bench_vibration': (118,),
    'bench_foxglove': (119,),
    'test_rig_lifecycle': (120, 121),            # DOMAIN, WAIT_DOMAIN
    'test_rig_faults': (122,),
    'test_fault_tool': (131,),
    'test_faults_live_rig': (132,),
    'test_cli_fuzz': tuple(range(140, 150)),
    'test_rig_rates': (162, 163),               # real_time_factor 0, 20 kHz
    'test_node_shutdown': (151, 152, 153),       # shared rig, replay, rig cycles
    'test_fleet': (170,),
    'bench_fleet': (171,),
}


def owners():
    """id -> list of modules that claim it (more than one is a clash)."""
    table = {}
    for module, ids in DOMAINS.items():
        for i in ids:
            table.setdefault(i, []).append(module)
    return table
