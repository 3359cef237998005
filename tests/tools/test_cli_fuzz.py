"""Bad input to every console script: NaN, inf, zero, negative, huge, wrong type, missing file,
garbage file, unwritable output. Each case asserts a non-zero exit, one error line that names
the argument, and no traceback; every command runs as a real subprocess (ROS nodes on their
own domains, tests/support/domains.py) and must end on its own (an accepted bad value runs on and
times out).

The cases are data: C(id, command prefix, the bad part, names the message may use). The
subprocesses run a few at a time in one module fixture and each case is its own test; ROS node
cases carry the ``ros`` mark and the whole module ``slow`` (about 250 cases: 9 min at load 10
on 2 cores).
A case that fails today stays in the file: KNOWN_FAILING gives it xfail(strict=True) and the
reason, so it shows in every run and turns into a failure once its command is fixed.
"""
import math
import os
import random
import re
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import pytest
from support.bagtools import VENV_BIN
from support.domains import DOMAINS

pytestmark = pytest.mark.slow

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FUZZ_DOMAINS = DOMAINS['test_cli_fuzz']
TIMEOUT_S = 40.0          # generous: the machine is shared; a refusal takes 1-5 s
PARALLEL = 3
UNWRITABLE = '/proc/dualrotor_fuzz/out'      # not creatable, not even by root


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple          # console script first; {placeholders} filled from the fixture files
    names: tuple         # the error line must contain one of these (the argument's name)

    @property
    def ros(self):       # every console script but dualrotor is a ROS node
        return self.argv[0] != 'dualrotor'


def C(case_id, prefix, bad, *names):
    return Case(case_id, tuple(shlex.split(f'{prefix} {bad}')), names)


SIMULATE = 'dualrotor simulate --out {out}/bag --duration 0.05 --quiet'
SWEEP = ('dualrotor sweep --parameter bearing_1.clearance --start 0 --stop 1e-6 --step 1e-6 '
         '--points 4 --transient-teq 1 --no-lyapunov --jobs 1 --quiet --out {out}/sweep')
TIMEBASE, SPECTRUM, POINCARE, ORBIT = (   # only the analysis the option feeds: runs end soon
    f'dualrotor analyze {{bag}} --out {{out}}/analysis --what {what}'
    for what in ('timebase', 'spectrum', 'poincare', 'orbit'))
BENCH = 'dualrotor bench --seconds 0.01 --repeats 1'
REPRODUCE = 'dualrotor reproduce --quick --quiet'
RAMP = 'ramp --timeout 2'
FAULT = 'fault --timeout 2'

CASES = [
    C('simulate-publish-rate-nan', SIMULATE,
      '--publish-rate nan', '--publish-rate', 'publish_rate'),
    C('simulate-publish-rate-inf', SIMULATE,
      '--publish-rate inf', '--publish-rate', 'publish_rate'),
    C('simulate-publish-rate-zero', SIMULATE, '--publish-rate 0', '--publish-rate', 'publish_rate'),
    C('simulate-publish-rate-negative', SIMULATE,
      '--publish-rate -1', '--publish-rate', 'publish_rate'),
    C('simulate-publish-rate-huge', SIMULATE,
      '--publish-rate 1e300', '--publish-rate', 'publish_rate'),
    C('simulate-publish-rate-text', SIMULATE,
      '--publish-rate fast', '--publish-rate', 'publish_rate'),
    C('simulate-preview-rate-nan', SIMULATE,
      '--preview-rate nan', '--preview-rate', 'preview_rate'),
    C('simulate-preview-rate-inf', SIMULATE,
      '--preview-rate inf', '--preview-rate', 'preview_rate'),
    C('simulate-preview-rate-zero', SIMULATE, '--preview-rate 0', '--preview-rate', 'preview_rate'),
    C('simulate-preview-rate-negative', SIMULATE,
      '--preview-rate -1', '--preview-rate', 'preview_rate'),
    C('simulate-preview-rate-huge', SIMULATE,
      '--preview-rate 1e300', '--preview-rate', 'preview_rate'),
    C('simulate-preview-rate-text', SIMULATE,
      '--preview-rate fast', '--preview-rate', 'preview_rate'),
    C('simulate-duration-nan', SIMULATE, '--duration nan', '--duration', 'duration'),
    C('simulate-duration-inf', SIMULATE, '--duration inf', '--duration', 'duration'),
    C('simulate-duration-zero', SIMULATE, '--duration 0', '--duration', 'duration'),
    C('simulate-duration-negative', SIMULATE, '--duration -1', '--duration', 'duration'),
    C('simulate-duration-text', SIMULATE, '--duration fast', '--duration', 'duration'),
    C('simulate-scenario-unknown', SIMULATE, '--scenario S9', 'scenario', 'S9'),
    C('simulate-set-nan', SIMULATE, '--set bearing_3.clearance=nan', 'bearing_3.clearance'),
    C('simulate-set-inf', SIMULATE, '--set pedestal_1.stiffness=inf', 'pedestal_1.stiffness'),
    C('simulate-set-negative', SIMULATE, '--set bearing_3.clearance=-1e-6', 'bearing_3.clearance'),
    C('simulate-set-huge', SIMULATE, '--set bearing_3.clearance=1e300', 'bearing_3.clearance'),
    C('simulate-set-zero', SIMULATE, '--set rotor_inner.mass=0', 'rotor_inner.mass'),
    C('simulate-set-text', SIMULATE, '--set bearing_3.clearance=wide', 'bearing_3.clearance'),
    C('simulate-set-unknown-key', SIMULATE,
      '--set bearing_9.clearance=1e-6', 'bearing_9.clearance'),
    C('simulate-set-no-equals', SIMULATE,
      '--set bearing_3.clearance', '--set', 'bearing_3.clearance'),
    C('simulate-out-unwritable', '',
      'dualrotor simulate --out /proc/dualrotor_fuzz/out --duration 0.05',
      '--out', '/proc/dualrotor_fuzz/out'),
    C('simulate-out-under-a-file', '',
      'dualrotor simulate --out {garbage}/bag --duration 0.05', '--out', '{garbage}'),
    C('simulate-compression-unknown', SIMULATE, '--compression rar', '--compression'),
    C('simulate-duration-huge', SIMULATE, '--duration 1e300', '--duration', 'duration'),
    C('simulate-set-no-equilibrium', SIMULATE,
      '--set pedestal_1.stiffness=1 --set pedestal_1.cubic_stiffness=0', 'divergence limit'),
    C('analyze-bag-missing', '', 'dualrotor analyze {missing}', '{missing}'),
    C('analyze-bag-garbage', '', 'dualrotor analyze {garbage}', '{garbage}'),
    C('analyze-bag-empty', '', 'dualrotor analyze {empty}', '{empty}'),
    C('analyze-bag-yaml', '', 'dualrotor analyze {bad_yaml}', '{bad_yaml}'),
    C('analyze-probe-unknown', TIMEBASE, '--probe no_such_probe', '--probe', 'no_such_probe'),
    C('analyze-what-unknown', '',
      'dualrotor analyze {bag} --out {out}/a --what horoscope', '--what', 'horoscope'),
    C('analyze-window-unknown', SPECTRUM, '--window porthole', '--window', 'porthole'),
    C('analyze-end-before-start', TIMEBASE, '--start 1.5 --end 0.5', '--end', '--start'),
    C('analyze-start-nan', TIMEBASE, '--start nan', '--start', 'start'),
    C('analyze-start-inf', TIMEBASE, '--start inf', '--start', 'start'),
    C('analyze-start-negative', TIMEBASE, '--start -1', '--start', 'start'),
    C('analyze-start-huge', TIMEBASE, '--start 1e300', '--start', 'start'),
    C('analyze-start-text', TIMEBASE, '--start abc', '--start', 'start'),
    C('analyze-end-nan', TIMEBASE, '--end nan', '--end', 'end'),
    C('analyze-end-inf', TIMEBASE, '--end inf', '--end', 'end'),
    C('analyze-end-zero', TIMEBASE, '--end 0', '--end', 'end'),
    C('analyze-end-negative', TIMEBASE, '--end -1', '--end', 'end'),
    C('analyze-end-huge', TIMEBASE, '--end 1e300', '--end', 'end'),
    C('analyze-end-text', TIMEBASE, '--end fast', '--end', 'end'),
    C('analyze-resolution-inf', SPECTRUM, '--resolution inf', '--resolution', 'resolution'),
    C('analyze-resolution-negative', SPECTRUM, '--resolution -1', '--resolution', 'resolution'),
    C('analyze-resolution-huge', SPECTRUM, '--resolution 1e300', '--resolution', 'resolution'),
    C('analyze-resolution-text', SPECTRUM, '--resolution fast', '--resolution', 'resolution'),
    C('analyze-fmax-text', SPECTRUM, '--fmax fast', '--fmax', 'fmax'),
    C('analyze-tol-um-text', POINCARE, '--tol-um fast', '--tol-um', 'tol_um'),
    C('analyze-orbit-revs-huge', ORBIT, '--orbit-revs 1e300', '--orbit-revs', 'orbit_revs'),
    C('analyze-orbit-revs-float', ORBIT, '--orbit-revs 2.5', '--orbit-revs', 'orbit_revs'),
    C('analyze-orbit-revs-text', ORBIT, '--orbit-revs many', '--orbit-revs', 'orbit_revs'),
    C('analyze-discard-huge', POINCARE, '--discard 1e300', '--discard', 'discard'),
    C('analyze-discard-text', POINCARE, '--discard some', '--discard', 'discard'),
    C('analyze-out-unwritable', '',
      'dualrotor analyze {bag} --what timebase --out /proc/dualrotor_fuzz/out', '--out', 'proc'),
    C('analyze-resolution-nan', SPECTRUM, '--resolution nan', '--resolution', 'resolution'),
    C('analyze-resolution-zero', SPECTRUM, '--resolution 0', '--resolution', 'resolution'),
    C('analyze-fmax-nan', SPECTRUM, '--fmax nan', '--fmax', 'fmax'),
    C('analyze-fmax-inf', SPECTRUM, '--fmax inf', '--fmax', 'fmax'),
    C('analyze-fmax-zero', SPECTRUM, '--fmax 0', '--fmax', 'fmax'),
    C('analyze-fmax-negative', SPECTRUM, '--fmax -1', '--fmax', 'fmax'),
    C('analyze-fmax-huge', SPECTRUM, '--fmax 1e300', '--fmax', 'fmax'),
    C('analyze-tol-um-nan', POINCARE, '--tol-um nan', '--tol-um', 'tol_um'),
    C('analyze-tol-um-inf', POINCARE, '--tol-um inf', '--tol-um', 'tol_um'),
    C('analyze-tol-um-zero', POINCARE, '--tol-um 0', '--tol-um', 'tol_um'),
    C('analyze-tol-um-negative', POINCARE, '--tol-um -1', '--tol-um', 'tol_um'),
    C('analyze-tol-um-huge', POINCARE, '--tol-um 1e300', '--tol-um', 'tol_um'),
    C('analyze-orbit-revs-zero', ORBIT, '--orbit-revs 0', '--orbit-revs', 'orbit_revs'),
    C('analyze-orbit-revs-negative', ORBIT, '--orbit-revs -3', '--orbit-revs', 'orbit_revs'),
    C('analyze-discard-negative', POINCARE, '--discard -1', '--discard', 'discard'),
    C('sweep-name-unknown', '', 'dualrotor sweep --sweep S9-b9 --out {out}/s', 'S9-b9'),
    C('sweep-parameter-unknown', SWEEP, '--parameter bearing_9.gap', 'bearing_9.gap'),
    C('sweep-set-bad', SWEEP, '--set bearing_3.clearance=nan', 'bearing_3.clearance'),
    C('sweep-start-text', SWEEP, '--start abc', '--start', 'start'),
    C('sweep-stop-inf', SWEEP, '--stop -inf', '--stop', 'stop'),
    C('sweep-stop-text', SWEEP, '--stop abc', '--stop', 'stop'),
    C('sweep-step-negative', SWEEP, '--step -1', '--step', 'step'),
    C('sweep-step-text', SWEEP, '--step fast', '--step', 'step'),
    C('sweep-points-zero', SWEEP, '--points 0', '--points', 'points'),
    C('sweep-points-negative', SWEEP, '--points -3', '--points', 'points'),
    C('sweep-points-huge', SWEEP, '--points 1e300', '--points', 'points'),
    C('sweep-points-float', SWEEP, '--points 2.5', '--points', 'points'),
    C('sweep-points-text', SWEEP, '--points many', '--points', 'points'),
    C('sweep-transient-teq-nan', SWEEP, '--transient-teq nan', '--transient-teq', 'transient_teq'),
    C('sweep-transient-teq-inf', SWEEP, '--transient-teq inf', '--transient-teq', 'transient_teq'),
    C('sweep-transient-teq-negative', SWEEP,
      '--transient-teq -1', '--transient-teq', 'transient_teq'),
    C('sweep-transient-teq-huge', SWEEP,
      '--transient-teq 1e300', '--transient-teq', 'transient_teq'),
    C('sweep-transient-teq-text', SWEEP, '--transient-teq abc', '--transient-teq', 'transient_teq'),
    C('sweep-jobs-huge', SWEEP, '--jobs 1e300', '--jobs', 'jobs'),
    C('sweep-out-unwritable', SWEEP, '--out /proc/dualrotor_fuzz/out', '--out', 'proc'),
    C('sweep-scheduler-garbage', SWEEP,
      '--scheduler not-an-address', '--scheduler', 'not-an-address'),
    C('sweep-start-nan', SWEEP, '--start nan', '--start', 'start'),
    C('sweep-start-inf', SWEEP, '--start inf', '--start', 'start'),
    C('sweep-stop-nan', SWEEP, '--stop nan', '--stop', 'stop'),
    C('sweep-step-nan', SWEEP, '--step nan', '--step', 'step'),
    C('sweep-step-inf', SWEEP, '--step inf', '--step', 'step'),
    C('sweep-step-zero', SWEEP, '--step 0', '--step', 'step'),
    C('sweep-step-huge', SWEEP, '--step 1e300', '--step', 'step'),
    C('sweep-jobs-zero', SWEEP, '--jobs 0', '--jobs', 'jobs'),
    C('sweep-jobs-negative', SWEEP, '--jobs -3', '--jobs', 'jobs'),
    C('sweep-support-beta-nan', SWEEP, '--support-beta nan', '--support-beta', 'support_beta'),
    C('sweep-support-beta-one', SWEEP, '--support-beta 1', '--support-beta', 'support_beta'),
    C('sweep-support-beta-negative', SWEEP,
      '--support-beta -0.1', '--support-beta', 'support_beta'),
    C('sweep-jobs-float', SWEEP, '--jobs 2.5', '--jobs', 'jobs'),
    C('sweep-jobs-text', SWEEP, '--jobs many', '--jobs', 'jobs'),
    C('sweep-dt-nan', SWEEP, '--dt nan', '--dt', 'dt'),
    C('sweep-dt-inf', SWEEP, '--dt inf', '--dt', 'dt'),
    C('sweep-dt-zero', SWEEP, '--dt 0', '--dt', 'dt'),
    C('sweep-dt-negative', SWEEP, '--dt -1', '--dt', 'dt'),
    C('sweep-dt-huge', SWEEP, '--dt 1e300', '--dt', 'dt'),
    C('sweep-dt-text', SWEEP, '--dt fast', '--dt', 'dt'),
    C('sweep-support-beta-text', SWEEP, '--support-beta abc', '--support-beta', 'support_beta'),
    C('sweep-hold-revs-zero', SWEEP, '--hold-revs 0', '--hold-revs', 'hold_revs'),
    C('sweep-hold-revs-negative', SWEEP, '--hold-revs -1', '--hold-revs', 'hold_revs'),
    C('sweep-hold-revs-nan', SWEEP, '--hold-revs nan', '--hold-revs', 'hold_revs'),
    C('sweep-record-revs-zero', SWEEP, '--record-revs 0', '--record-revs', 'record_revs'),
    C('sweep-record-revs-negative', SWEEP, '--record-revs -1', '--record-revs', 'record_revs'),
    C('sweep-record-revs-nan', SWEEP, '--record-revs nan', '--record-revs', 'record_revs'),
    C('sweep-continuation-teq-nan', SWEEP,
      '--continuation-teq nan', '--continuation-teq', 'continuation_teq'),
    C('bag-info-missing', '', 'dualrotor bag info {missing}', '{missing}'),
    C('bag-info-garbage', '', 'dualrotor bag info {garbage}', '{garbage}'),
    C('bag-info-empty', '', 'dualrotor bag info {empty}', '{empty}'),
    C('bag-info-yaml', '', 'dualrotor bag info {bad_yaml}', '{bad_yaml}'),
    C('bag-info-directory', '', 'dualrotor bag info {empty_dir}', '{empty_dir}'),
    C('bag-recover-missing', '', 'dualrotor bag recover {missing}', '{missing}'),
    C('bag-recover-garbage', '', 'dualrotor bag recover {garbage}', '{garbage}'),
    C('bag-recover-empty', '', 'dualrotor bag recover {empty}', '{empty}'),
    C('bag-recover-yaml', '', 'dualrotor bag recover {bad_yaml}', '{bad_yaml}'),
    C('bag-recover-directory', '', 'dualrotor bag recover {empty_dir}', '{empty_dir}'),
    C('bag-recover-out-unwritable', '',
      'dualrotor bag recover {bag} --out /proc/dualrotor_fuzz/out', '--out', 'proc'),
    C('bag-unknown-subcommand', '', 'dualrotor bag fix {bag}', 'fix'),
    C('sweep-speed-ratio-nan', SWEEP, '--speed-ratio nan', '--speed-ratio', 'speed_ratio'),
    C('sweep-speed-ratio-negative', SWEEP, '--speed-ratio -1', '--speed-ratio', 'speed_ratio'),
    C('sweep-speed-ratio-huge', SWEEP, '--speed-ratio 1e300', '--speed-ratio', 'speed_ratio'),
    C('sweep-continuation-teq-negative', SWEEP,
      '--continuation-teq -1', '--continuation-teq', 'continuation_teq'),
    C('bench-dt-text', BENCH, '--dt fast', '--dt', 'dt'),
    C('bench-seconds-text', '',
      'dualrotor bench --repeats 1 --seconds fast', '--seconds', 'seconds'),
    C('bench-repeats-huge', '',
      'dualrotor bench --seconds 0.01 --repeats 1e300', '--repeats', 'repeats'),
    C('bench-repeats-float', '',
      'dualrotor bench --seconds 0.01 --repeats 2.5', '--repeats', 'repeats'),
    C('bench-repeats-text', '',
      'dualrotor bench --seconds 0.01 --repeats many', '--repeats', 'repeats'),
    C('dualrotor-unknown-command', '', 'dualrotor fly', 'fly'),
    C('bench-scenario-unknown', BENCH, '--scenario S9', 'S9'),
    C('bench-dt-nan', BENCH, '--dt nan', '--dt', 'dt'),
    C('bench-dt-inf', BENCH, '--dt inf', '--dt', 'dt'),
    C('bench-dt-zero', BENCH, '--dt 0', '--dt', 'dt'),
    C('bench-dt-negative', BENCH, '--dt -1', '--dt', 'dt'),
    C('bench-dt-huge', BENCH, '--dt 1e300', '--dt', 'dt'),
    C('bench-dt-not-a-sample-divisor', BENCH, '--dt 3.3e-7', '--dt', 'dt'),
    C('bench-seconds-nan', '', 'dualrotor bench --repeats 1 --seconds nan', '--seconds', 'seconds'),
    C('bench-seconds-inf', '', 'dualrotor bench --repeats 1 --seconds inf', '--seconds', 'seconds'),
    C('bench-seconds-zero', '', 'dualrotor bench --repeats 1 --seconds 0', '--seconds', 'seconds'),
    C('bench-seconds-negative', '',
      'dualrotor bench --repeats 1 --seconds -1', '--seconds', 'seconds'),
    C('bench-seconds-huge', '',
      'dualrotor bench --repeats 1 --seconds 1e300', '--seconds', 'seconds'),
    C('bench-repeats-zero', '',
      'dualrotor bench --seconds 0.01 --repeats 0', '--repeats', 'repeats'),
    C('bench-repeats-negative', '',
      'dualrotor bench --seconds 0.01 --repeats -3', '--repeats', 'repeats'),
    C('reproduce-out-unwritable', REPRODUCE, '--out /proc/dualrotor_fuzz/out', '--out', 'proc'),
    C('reproduce-jobs-zero', REPRODUCE, '--out {out}/r --jobs 0', '--jobs', 'jobs'),
    C('reproduce-jobs-negative', REPRODUCE, '--out {out}/r --jobs -3', '--jobs', 'jobs'),
    C('reproduce-jobs-huge', REPRODUCE, '--out {out}/r --jobs 1e300', '--jobs', 'jobs'),
    C('reproduce-jobs-float', REPRODUCE, '--out {out}/r --jobs 2.5', '--jobs', 'jobs'),
    C('reproduce-jobs-text', REPRODUCE, '--out {out}/r --jobs many', '--jobs', 'jobs'),
    C('rig-params-file-missing', '', 'rig --ros-args --params-file {missing}', '{missing}'),
    C('rig-params-file-malformed', '', 'rig --ros-args --params-file {bad_yaml}', '{bad_yaml}'),
    C('rig-params-file-wrong-shape', '',
      'rig --ros-args --params-file {wrong_yaml}', '{wrong_yaml}'),
    C('rig-param-publish_rate-nan', '', 'rig --ros-args -p publish_rate:=.nan', 'publish_rate'),
    C('rig-param-publish_rate-inf', '', 'rig --ros-args -p publish_rate:=.inf', 'publish_rate'),
    C('rig-param-publish_rate-zero', '', 'rig --ros-args -p publish_rate:=0.0', 'publish_rate'),
    C('rig-param-publish_rate-negative', '',
      'rig --ros-args -p publish_rate:=-1.0', 'publish_rate'),
    C('rig-param-publish_rate-huge', '', 'rig --ros-args -p publish_rate:=1e300', 'publish_rate'),
    C('rig-param-publish_rate-text', '', 'rig --ros-args -p publish_rate:=fast', 'publish_rate'),
    C('rig-param-preview_rate-nan', '', 'rig --ros-args -p preview_rate:=.nan', 'preview_rate'),
    C('rig-param-preview_rate-inf', '', 'rig --ros-args -p preview_rate:=.inf', 'preview_rate'),
    C('rig-param-preview_rate-zero', '', 'rig --ros-args -p preview_rate:=0.0', 'preview_rate'),
    C('rig-param-preview_rate-negative', '',
      'rig --ros-args -p preview_rate:=-1.0', 'preview_rate'),
    C('rig-param-preview_rate-huge', '', 'rig --ros-args -p preview_rate:=1e300', 'preview_rate'),
    C('rig-param-preview_rate-text', '', 'rig --ros-args -p preview_rate:=fast', 'preview_rate'),
    C('rig-param-real_time_factor-nan', '',
      'rig --ros-args -p real_time_factor:=.nan', 'real_time_factor'),
    C('rig-param-real_time_factor-inf', '',
      'rig --ros-args -p real_time_factor:=.inf', 'real_time_factor'),
    C('rig-param-real_time_factor-negative', '',
      'rig --ros-args -p real_time_factor:=-1.0', 'real_time_factor'),
    C('rig-param-real_time_factor-huge', '',
      'rig --ros-args -p real_time_factor:=1e300', 'real_time_factor'),
    C('rig-param-real_time_factor-text', '',
      'rig --ros-args -p real_time_factor:=fast', 'real_time_factor'),
    C('rig-param-bearing_3.clearance-nan', '',
      'rig --ros-args -p bearing_3.clearance:=.nan', 'bearing_3.clearance'),
    C('rig-param-bearing_3.clearance-negative', '',
      'rig --ros-args -p bearing_3.clearance:=-1.0e-6', 'bearing_3.clearance'),
    C('rig-param-bearing_3.clearance-huge', '',
      'rig --ros-args -p bearing_3.clearance:=1.0', 'bearing_3.clearance'),
    C('rig-param-bearing_3.clearance-text', '',
      'rig --ros-args -p bearing_3.clearance:=wide', 'bearing_3.clearance'),
    C('rig-param-pedestal_1.stiffness-zero', '',
      'rig --ros-args -p pedestal_1.stiffness:=0.0', 'pedestal_1.stiffness'),
    C('rig-param-pedestal_1.stiffness-inf', '',
      'rig --ros-args -p pedestal_1.stiffness:=.inf', 'pedestal_1.stiffness'),
    C('rig-param-scenario-unknown', '', 'rig --ros-args -p scenario:=S9', 'scenario'),
    C('rig-param-scenario-number', '', 'rig --ros-args -p scenario:=3', 'scenario'),
    C('rig-param-simulation.sample_rate-zero', '',
      'rig --ros-args -p simulation.sample_rate:=0.0', 'simulation.sample_rate'),
    C('rig-param-simulation.sample_rate-odd', '',
      'rig --ros-args -p simulation.sample_rate:=7777.0', 'simulation.sample_rate'),
    C('rig-params-file-garbage', '', 'rig --ros-args --params-file {garbage}', '{garbage}'),
    C('recorder-params-file-missing', '',
      'recorder --ros-args --params-file {missing}', '{missing}'),
    C('recorder-params-file-malformed', '',
      'recorder --ros-args --params-file {bad_yaml}', '{bad_yaml}'),
    C('recorder-params-file-wrong-shape', '',
      'recorder --ros-args --params-file {wrong_yaml}', '{wrong_yaml}'),
    C('recorder-param-output_dir-unwritable', '',
      'recorder --ros-args -p output_dir:=/proc/dualrotor_fuzz/out',
      'output_dir', '/proc/dualrotor_fuzz/out'),
    C('recorder-param-output_dir-under-a-file', '',
      'recorder --ros-args -p output_dir:={garbage}/bag', 'output_dir', '{garbage}/bag'),
    C('recorder-param-chunk_size-text', '', 'recorder --ros-args -p chunk_size:=big', 'chunk_size'),
    C('recorder-param-compression-unknown', '',
      'recorder --ros-args -p compression:=rar', 'compression'),
    C('recorder-params-file-garbage', '',
      'recorder --ros-args --params-file {garbage}', '{garbage}'),
    C('recorder-param-chunk_size-zero', '', 'recorder --ros-args -p chunk_size:=0', 'chunk_size'),
    C('recorder-param-chunk_size-negative', '',
      'recorder --ros-args -p chunk_size:=-1', 'chunk_size'),
    C('recorder-param-queue_depth-zero', '',
      'recorder --ros-args -p queue_depth:=0', 'queue_depth'),
    C('recorder-param-queue_depth-negative', '',
      'recorder --ros-args -p queue_depth:=-5', 'queue_depth'),
    C('recorder-param-split_size_bytes-negative', '',
      'recorder --ros-args -p split_size_bytes:=-1', 'split_size_bytes'),
    C('recorder-param-split_duration_s-negative', '',
      'recorder --ros-args -p split_duration_s:=-1.0', 'split_duration_s'),
    C('recorder-param-split_duration_s-nan', '',
      'recorder --ros-args -p split_duration_s:=.nan', 'split_duration_s'),
    C('recorder-param-drain_interval_s-zero', '',
      'recorder --ros-args -p drain_interval_s:=0.0', 'drain_interval_s'),
    C('recorder-param-drain_interval_s-nan', '',
      'recorder --ros-args -p drain_interval_s:=.nan', 'drain_interval_s'),
    C('replay-bag-missing', '', 'replay {missing}', '{missing}'),
    C('replay-bag-garbage', '', 'replay {garbage}', '{garbage}'),
    C('replay-bag-empty', '', 'replay {empty}', '{empty}'),
    C('replay-bag-none', '', 'replay', 'bag'),
    C('replay-rate-nan', '', 'replay {bag} --rate nan', '--rate', 'rate'),
    C('replay-rate-inf', '', 'replay {bag} --rate inf', '--rate', 'rate'),
    C('replay-rate-zero', '', 'replay {bag} --rate 0', '--rate', 'rate'),
    C('replay-rate-negative', '', 'replay {bag} --rate -1', '--rate', 'rate'),
    C('replay-rate-huge', '', 'replay {bag} --rate 1e300', '--rate', 'rate'),
    C('replay-rate-text', '', 'replay {bag} --rate fast', '--rate', 'rate'),
    C('replay-start-offset-nan', '',
      'replay {bag} --start-offset nan', '--start-offset', 'start_offset'),
    C('replay-start-offset-inf', '',
      'replay {bag} --start-offset inf', '--start-offset', 'start_offset'),
    C('replay-start-offset-negative', '',
      'replay {bag} --start-offset -1', '--start-offset', 'start_offset'),
    C('replay-start-offset-huge', '',
      'replay {bag} --start-offset 1e300', '--start-offset', 'start_offset'),
    C('replay-start-offset-text', '',
      'replay {bag} --start-offset abc', '--start-offset', 'start_offset'),
    C('replay-clock-nan', '', 'replay {bag} --clock nan', '--clock', 'clock'),
    C('replay-clock-inf', '', 'replay {bag} --clock inf', '--clock', 'clock'),
    C('replay-clock-negative', '', 'replay {bag} --clock -1', '--clock', 'clock'),
    C('replay-clock-huge', '', 'replay {bag} --clock 1e300', '--clock', 'clock'),
    C('replay-clock-text', '', 'replay {bag} --clock fast', '--clock', 'clock'),
    C('replay-delay-nan', '', 'replay {bag} --delay nan', '--delay', 'delay'),
    C('replay-delay-inf', '', 'replay {bag} --delay inf', '--delay', 'delay'),
    C('replay-delay-negative', '', 'replay {bag} --delay -1', '--delay', 'delay'),
    C('replay-delay-huge', '', 'replay {bag} --delay 1e300', '--delay', 'delay'),
    C('replay-delay-text', '', 'replay {bag} --delay abc', '--delay', 'delay'),
    C('ramp-to-rpm-nan', RAMP, '--to-rpm nan', '--to-rpm', 'to_rpm'),
    C('ramp-to-rpm-inf', RAMP, '--to-rpm inf', '--to-rpm', 'to_rpm'),
    C('ramp-to-rpm-text', RAMP, '--to-rpm fast', '--to-rpm', 'to_rpm'),
    C('ramp-from-rpm-nan', RAMP, '--to-rpm 100 --from-rpm nan', '--from-rpm', 'from_rpm'),
    C('ramp-rate-rpm-per-s-nan', RAMP,
      '--to-rpm 100 --rate-rpm-per-s nan', '--rate-rpm-per-s', 'rate_rpm_per_s'),
    C('ramp-rate-rpm-per-s-inf', RAMP,
      '--to-rpm 100 --rate-rpm-per-s inf', '--rate-rpm-per-s', 'rate_rpm_per_s'),
    C('ramp-rate-rpm-per-s-zero', RAMP,
      '--to-rpm 100 --rate-rpm-per-s 0', '--rate-rpm-per-s', 'rate_rpm_per_s'),
    C('ramp-rate-rpm-per-s-negative', RAMP,
      '--to-rpm 100 --rate-rpm-per-s -1', '--rate-rpm-per-s', 'rate_rpm_per_s'),
    C('ramp-rate-rpm-per-s-text', RAMP,
      '--to-rpm 100 --rate-rpm-per-s fast', '--rate-rpm-per-s', 'rate_rpm_per_s'),
    C('ramp-publish-rate-zero', RAMP,
      '--to-rpm 100 --publish-rate 0', '--publish-rate', 'publish_rate'),
    C('ramp-publish-rate-negative', RAMP,
      '--to-rpm 100 --publish-rate -1', '--publish-rate', 'publish_rate'),
    C('ramp-publish-rate-text', RAMP,
      '--to-rpm 100 --publish-rate fast', '--publish-rate', 'publish_rate'),
    C('ramp-timeout-text', '', 'ramp --to-rpm 100 --timeout fast', '--timeout', 'timeout'),
    C('ramp-profile-missing', RAMP, '--profile {missing}', '{missing}'),
    C('ramp-rotor-unknown', RAMP, '--rotor middle --to-rpm 100', '--rotor'),
    C('ramp-to-rpm-negative', RAMP, '--to-rpm -100', '--to-rpm', 'to_rpm'),
    C('ramp-to-rpm-huge', RAMP, '--to-rpm 1e300', '--to-rpm', 'to_rpm'),
    C('ramp-from-rpm-negative', RAMP, '--to-rpm 100 --from-rpm -100', '--from-rpm', 'from_rpm'),
    C('ramp-from-rpm-huge', RAMP, '--to-rpm 100 --from-rpm 1e300', '--from-rpm', 'from_rpm'),
    C('ramp-rate-rpm-per-s-huge', RAMP,
      '--to-rpm 100 --rate-rpm-per-s 1e300', '--rate-rpm-per-s', 'rate_rpm_per_s'),
    C('ramp-publish-rate-nan', RAMP,
      '--to-rpm 100 --publish-rate nan', '--publish-rate', 'publish_rate'),
    C('ramp-publish-rate-inf', RAMP,
      '--to-rpm 100 --publish-rate inf', '--publish-rate', 'publish_rate'),
    C('ramp-publish-rate-huge', RAMP,
      '--to-rpm 100 --publish-rate 1e300', '--publish-rate', 'publish_rate'),
    C('ramp-timeout-nan', '', 'ramp --to-rpm 100 --timeout nan', '--timeout', 'timeout'),
    C('ramp-timeout-inf', '', 'ramp --to-rpm 100 --timeout inf', '--timeout', 'timeout'),
    C('ramp-timeout-zero', '', 'ramp --to-rpm 100 --timeout 0', '--timeout', 'timeout'),
    C('ramp-timeout-negative', '', 'ramp --to-rpm 100 --timeout -1', '--timeout', 'timeout'),
    C('ramp-timeout-huge', '', 'ramp --to-rpm 100 --timeout 1e300', '--timeout', 'timeout'),
    C('ramp-profile-garbage', RAMP, '--profile {garbage}', '{garbage}'),
    C('ramp-profile-malformed', RAMP, '--profile {bad_yaml}', '{bad_yaml}'),
    C('ramp-profile-wrong-shape', RAMP, '--profile {wrong_yaml}', '{wrong_yaml}'),
    C('monitor-window-nan', '', 'monitor --count 1 --window nan', '--window', 'window'),
    C('monitor-window-inf', '', 'monitor --count 1 --window inf', '--window', 'window'),
    C('monitor-window-zero', '', 'monitor --count 1 --window 0', '--window', 'window'),
    C('monitor-window-negative', '', 'monitor --count 1 --window -1', '--window', 'window'),
    C('monitor-window-huge', '', 'monitor --count 1 --window 1e300', '--window', 'window'),
    C('monitor-window-text', '', 'monitor --count 1 --window fast', '--window', 'window'),
    C('monitor-period-nan', '', 'monitor --count 1 --period nan', '--period', 'period'),
    C('monitor-period-inf', '', 'monitor --count 1 --period inf', '--period', 'period'),
    C('monitor-period-zero', '', 'monitor --count 1 --period 0', '--period', 'period'),
    C('monitor-period-negative', '', 'monitor --count 1 --period -1', '--period', 'period'),
    C('monitor-period-huge', '', 'monitor --count 1 --period 1e300', '--period', 'period'),
    C('monitor-period-text', '', 'monitor --count 1 --period fast', '--period', 'period'),
    C('monitor-count-negative', '', 'monitor --count -1', '--count', 'count'),
    C('monitor-count-huge', '', 'monitor --count 1e300', '--count', 'count'),
    C('monitor-count-text', '', 'monitor --count few', '--count', 'count'),
    C('monitor-window-tiny', '', 'monitor --count 1 --window 1e-4', '--window', 'window'),
    C('monitor-params-file-missing', '',
      'monitor --count 1 --ros-args --params-file {missing}', '{missing}'),
    C('monitor-params-file-garbage', '',
      'monitor --count 1 --ros-args --params-file {garbage}', '{garbage}'),
    C('monitor-params-file-malformed', '',
      'monitor --count 1 --ros-args --params-file {bad_yaml}', '{bad_yaml}'),
    C('monitor-params-file-wrong-shape', '',
      'monitor --count 1 --ros-args --params-file {wrong_yaml}', '{wrong_yaml}'),
    C('foxglove_server-param-port-negative', '', 'foxglove_server --ros-args -p port:=-1', 'port'),
    C('foxglove_server-param-port-huge', '', 'foxglove_server --ros-args -p port:=70000', 'port'),
    C('foxglove_server-param-port-text', '', 'foxglove_server --ros-args -p port:=http', 'port'),
    C('foxglove_server-param-address-garbage', '',
      'foxglove_server --ros-args -p address:=not..an..address', 'address'),
    C('foxglove_server-param-message_backlog_size-zero', '',
      'foxglove_server --ros-args -p message_backlog_size:=0', 'message_backlog_size'),
    C('foxglove_server-param-message_backlog_size-negative', '',
      'foxglove_server --ros-args -p message_backlog_size:=-1', 'message_backlog_size'),
    C('foxglove_server-param-discovery_interval_s-zero', '',
      'foxglove_server --ros-args -p discovery_interval_s:=0.0', 'discovery_interval_s'),
    C('foxglove_server-param-discovery_interval_s-nan', '',
      'foxglove_server --ros-args -p discovery_interval_s:=.nan', 'discovery_interval_s'),
    C('foxglove_server-params-file-missing', '',
      'foxglove_server --ros-args --params-file {missing}', '{missing}'),
    C('foxglove_server-params-file-garbage', '',
      'foxglove_server --ros-args --params-file {garbage}', '{garbage}'),
    C('foxglove_server-params-file-malformed', '',
      'foxglove_server --ros-args --params-file {bad_yaml}', '{bad_yaml}'),
    C('foxglove_server-params-file-wrong-shape', '',
      'foxglove_server --ros-args --params-file {wrong_yaml}', '{wrong_yaml}'),
    C('vibration-param-window_s-nan', '', 'vibration --ros-args -p window_s:=.nan', 'window_s'),
    C('vibration-param-window_s-zero', '', 'vibration --ros-args -p window_s:=0.0', 'window_s'),
    C('vibration-param-window_s-negative', '',
      'vibration --ros-args -p window_s:=-1.0', 'window_s'),
    C('vibration-param-window_s-text', '', 'vibration --ros-args -p window_s:=long', 'window_s'),
    C('vibration-param-period_s-nan', '', 'vibration --ros-args -p period_s:=.nan', 'period_s'),
    C('vibration-param-period_s-zero', '', 'vibration --ros-args -p period_s:=0.0', 'period_s'),
    C('vibration-param-period_s-negative', '',
      'vibration --ros-args -p period_s:=-1.0', 'period_s'),
    C('vibration-param-period_s-text', '', 'vibration --ros-args -p period_s:=long', 'period_s'),
    C('vibration-param-orbit_period_s-nan', '',
      'vibration --ros-args -p orbit_period_s:=.nan', 'orbit_period_s'),
    C('vibration-param-orbit_period_s-zero', '',
      'vibration --ros-args -p orbit_period_s:=0.0', 'orbit_period_s'),
    C('vibration-param-orbit_period_s-negative', '',
      'vibration --ros-args -p orbit_period_s:=-1.0', 'orbit_period_s'),
    C('vibration-param-orbit_period_s-text', '',
      'vibration --ros-args -p orbit_period_s:=long', 'orbit_period_s'),
    C('vibration-param-orbit_span_s-nan', '',
      'vibration --ros-args -p orbit_span_s:=.nan', 'orbit_span_s'),
    C('vibration-param-orbit_span_s-zero', '',
      'vibration --ros-args -p orbit_span_s:=0.0', 'orbit_span_s'),
    C('vibration-param-orbit_span_s-negative', '',
      'vibration --ros-args -p orbit_span_s:=-1.0', 'orbit_span_s'),
    C('vibration-param-orbit_span_s-text', '',
      'vibration --ros-args -p orbit_span_s:=long', 'orbit_span_s'),
    C('vibration-params-file-missing', '',
      'vibration --ros-args --params-file {missing}', '{missing}'),
    C('vibration-params-file-garbage', '',
      'vibration --ros-args --params-file {garbage}', '{garbage}'),
    C('vibration-params-file-malformed', '',
      'vibration --ros-args --params-file {bad_yaml}', '{bad_yaml}'),
    C('vibration-params-file-wrong-shape', '',
      'vibration --ros-args --params-file {wrong_yaml}', '{wrong_yaml}'),
    C('fault-schedule-missing', FAULT, '--schedule {missing}', '{missing}'),
    C('fault-schedule-garbage', FAULT, '--schedule {garbage}', '{garbage}'),
    C('fault-schedule-wrong-shape', FAULT, '--schedule {wrong_yaml}', '{wrong_yaml}'),
    C('fault-set-odd-pairs', FAULT,
      'set bearing_1.inner_race_defect_depth', 'bearing_1.inner_race_defect_depth', 'KEY VALUE'),
    C('fault-timeout-nan', '', 'fault show --timeout nan', '--timeout', 'timeout'),
    C('fault-timeout-inf', '', 'fault show --timeout inf', '--timeout', 'timeout'),
    C('fault-timeout-zero', '', 'fault show --timeout 0', '--timeout', 'timeout'),
    C('fault-timeout-negative', '', 'fault show --timeout -1', '--timeout', 'timeout'),
    C('fault-timeout-huge', '', 'fault show --timeout 1e300', '--timeout', 'timeout'),
    C('fault-timeout-text', '', 'fault show --timeout fast', '--timeout', 'timeout'),
    C('fault-schedule-malformed', FAULT, '--schedule {bad_yaml}', '{bad_yaml}'),
    C('fault-set-nan', FAULT,
      'set bearing_1.inner_race_defect_depth nan', 'bearing_1.inner_race_defect_depth'),
    C('fault-set-negative', FAULT,
      'set bearing_1.inner_race_defect_depth -1e-6', 'bearing_1.inner_race_defect_depth'),
    C('fault-set-text', FAULT,
      'set bearing_1.inner_race_defect_depth deep', 'bearing_1.inner_race_defect_depth'),
    C('fault-set-unknown-key', FAULT, 'set bearing_9.crack 1', 'bearing_9.crack'),
    # files given where a schedule, a bag or an output directory is expected
    C('simulate-faults-missing', SIMULATE, '--faults {missing}', '--faults', '{missing}'),
    C('simulate-faults-garbage', SIMULATE, '--faults {garbage}', '--faults', '{garbage}'),
    C('simulate-faults-malformed', SIMULATE, '--faults {bad_yaml}', '--faults', '{bad_yaml}'),
    C('simulate-faults-wrong-shape', SIMULATE, '--faults {wrong_yaml}', '--faults',
      '{wrong_yaml}'),
    C('reproduce-out-under-a-file', REPRODUCE, '--out {garbage}/r', '--out', '{garbage}'),
    C('analyze-bag-empty-directory', '', 'dualrotor analyze {empty_dir} --out {out}/a',
      '{empty_dir}'),
    C('bag-info-strict-garbage', '', 'dualrotor bag info --strict {garbage}', '{garbage}'),
    C('replay-topics-unknown', '', 'replay {bag} --topics /no_such_topic', '/no_such_topic'),
    C('fault-schedule-directory', FAULT, '--schedule {empty_dir}', '--schedule',
      '{empty_dir}'),
]
# case id -> why it fails today (xfail, strict: a fixed command makes the run fail until the
# entry goes). None at present: the last ones were fixed with their commands.
KNOWN_FAILING = {}
COMMANDS = {}
for _case in CASES:
    COMMANDS.setdefault(_case.argv[0], []).append(_case)


# -- running ---------------------------------------------------------------------------------
def make_files(root):
    """The files the placeholders name."""
    from support.synthetic import write_synthetic_bag
    files = {'missing': os.path.join(root, 'no_such.mcap'),
             'garbage': os.path.join(root, 'garbage.mcap'),
             'empty': os.path.join(root, 'empty.mcap'),
             'bad_yaml': os.path.join(root, 'malformed.yaml'),
             'wrong_yaml': os.path.join(root, 'wrong_shape.yaml'),
             'empty_dir': os.path.join(root, 'empty_dir'),
             'bag': os.path.join(root, 'good_bag')}
    rnd = random.Random(7)
    with open(files['garbage'], 'wb') as f:
        f.write(bytes(rnd.randrange(256) for _ in range(4096)))
    open(files['empty'], 'wb').close()
    with open(files['bad_yaml'], 'w') as f:
        f.write('rig:\n  ros__parameters: {publish_rate: [1.0, \n  - :: ]]\n')
    with open(files['wrong_yaml'], 'w') as f:
        f.write('- 1\n- two\n- {three: 3}\n')
    os.mkdir(files['empty_dir'])
    write_synthetic_bag(files['bag'], duration=2.0)
    return files


def fill(text, files, out):
    return text.format(out=out, **files)


def run_case(case, files, root, domain):
    out = os.path.join(root, 'out', case.id)
    os.makedirs(out)
    argv = [fill(a, files, out) for a in case.argv]
    argv[0] = os.path.join(VENV_BIN, argv[0])
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', COLUMNS='100')
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, cwd=out, env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
        timed_out = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            stdout, stderr = proc.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
        timed_out = True
    return dict(argv=argv, rc=proc.returncode, stdout=stdout, stderr=stderr,
                timed_out=timed_out, seconds=time.monotonic() - t0,
                names=[fill(n, files, out) for n in case.names])


USAGE_CONTINUATION = re.compile(r'^\s+\S')
QUIET_LOG = re.compile(r'^\[(INFO|DEBUG)\]|^\d{4}-\d\d-\d\d .*\[(INFO|DEBUG)\]')


def message_lines(stderr):
    """What the user is told: stderr without argparse's usage block and INFO/DEBUG logs."""
    lines, in_usage = [], False
    for line in stderr.splitlines():
        if line.startswith('usage:'):
            in_usage = True
            continue
        if in_usage and USAGE_CONTINUATION.match(line):
            continue
        in_usage = False
        if line.strip() and not QUIET_LOG.match(line):
            lines.append(line)
    return lines


def verdict(result):
    """None when the command refused cleanly, else what went wrong."""
    if result['timed_out']:
        return f"did not exit within {TIMEOUT_S:g} s (the bad value was accepted)"
    if 'Traceback' in result['stderr'] or 'Traceback' in result['stdout']:
        return 'traceback'
    if result['rc'] == 0:
        return 'exit code 0'
    lines = message_lines(result['stderr'])
    if len(lines) != 1:
        return f'{len(lines)} message lines instead of one'
    if not any(name in lines[0] for name in result['names']):
        return f"the message does not name {' or '.join(result['names'])}"
    return None


WARM_UP = ('import numpy as np; from dualrotor_ros.model import Simulator, load_parameters; '
           'Simulator(load_parameters("S2")).advance(10)')


def run_selected(request, tmp_path_factory, cases):
    """Run the cases of the calling module that this session selected; case id -> result."""
    # One model start first: the byte code of the package is compiled before the timed cases.
    subprocess.run([sys.executable, '-c', WARM_UP], cwd=REPO, check=True, capture_output=True)
    root = str(tmp_path_factory.mktemp('fuzz'))
    files = make_files(root)
    selected = {item.callspec.params['case'].id for item in request.session.items
                if item.module is request.module and hasattr(item, 'callspec')
                and 'case' in item.callspec.params}
    todo = [c for c in cases if c.id in selected]
    with ThreadPoolExecutor(PARALLEL) as pool:
        futures = {c.id: pool.submit(run_case, c, files, root, FUZZ_DOMAINS[i % len(FUZZ_DOMAINS)])
                   for i, c in enumerate(todo)}
        return {k: f.result() for k, f in futures.items()}


@pytest.fixture(scope='module')
def results(request, tmp_path_factory):
    return run_selected(request, tmp_path_factory, CASES)


def _param(case):
    marks = [pytest.mark.ros] if case.ros else []
    if case.id in KNOWN_FAILING:
        marks.append(pytest.mark.xfail(strict=True, reason=KNOWN_FAILING[case.id]))
    return pytest.param(case, id=case.id, marks=marks)


@pytest.mark.parametrize('case', [_param(c) for c in CASES])
def test_bad_input_is_refused_in_one_line(case, results):
    result = results[case.id]
    problem = verdict(result)
    assert problem is None, (f"{' '.join(result['argv'])}: {problem} (exit {result['rc']})\n"
                             f"stderr:\n{result['stderr'][-3000:]}")


def test_known_failing_cases_are_cases():
    assert set(KNOWN_FAILING) <= {c.id for c in CASES}
    assert len({c.id for c in CASES}) == len(CASES)


def test_every_console_script_has_cases():
    from importlib.metadata import entry_points
    scripts = {ep.name for ep in entry_points(group='console_scripts')
               if ep.value.startswith('dualrotor_ros')}
    assert scripts == set(COMMANDS)


def test_verdict_catches_each_failure_mode():
    # The check must be able to fail: feed it what a broken command prints.
    ok = dict(timed_out=False, rc=2, stdout='', names=['--rate'],
              stderr='usage: x [-h]\n       [--rate R]\nx: error: argument --rate: bad, got nan\n')
    assert verdict(ok) is None
    assert 'traceback' in verdict(dict(ok, stderr='Traceback (most recent call last):\n'))
    assert 'exit code 0' in verdict(dict(ok, rc=0))
    assert 'did not exit' in verdict(dict(ok, timed_out=True))
    assert 'message lines' in verdict(dict(ok, stderr='error one\nerror two\n'))
    assert 'does not name' in verdict(dict(ok, stderr='x: error: something is wrong\n'))
    assert math.isfinite(TIMEOUT_S) and sys.executable
