"""The ``dualrotor`` command: one entry point, one subcommand module per concept.

Each subcommand lives beside the code it drives and exposes ``main(argv) -> int``; this file
only dispatches, so importing it never pulls in ROS, numba or matplotlib.

A safety net around every subcommand: no traceback reaches a user. A domain error
(ParameterError, StaticSolveError, BagError, AnalysisError, or an OSError such as a missing or
unwritable file) prints ``dualrotor <cmd>: error: <message>``, anything unexpected
``dualrotor <cmd>: error: <ExceptionType>: <message>``, both on one line, exit code 1; Ctrl-C
ends quietly with exit code 130. Set ``DUALROTOR_DEBUG=1`` in the environment to get the full
traceback instead (for developers).
"""
from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Sequence

SUBCOMMANDS = {
    'simulate': ('dualrotor_ros.tools.simulate', 'run the model without ROS and write a bag'),
    'bench': ('dualrotor_ros.tools.bench', 'benchmark the stepping kernel'),
    'bag': ('dualrotor_ros.bag.cli', 'bag tools: info, recover'),
    'analyze': ('dualrotor_ros.analysis.cli', 'analyse a recording (orbits, spectra, ...)'),
    'sweep': ('dualrotor_ros.studies.sweep', 'bifurcation, 2-D map and resonance sweeps'),
    'reproduce': ('dualrotor_ros.studies.reproduce', "regenerate the paper's figures"),
    'identify': ('dualrotor_ros.studies.identify', "search one overlay for the paper's routes"),
    'campaign': ('dualrotor_ros.studies.campaign', 'many labelled fault runs from a spec'),
    'fleet': ('dualrotor_ros.tools.fleet', 'N rigs on one ROS graph, one namespace each'),
}

# Errors that carry a message meant for the user: (module, class). Looked up only after one was
# raised (the subcommand has imported its module by then), so this file stays light.
DOMAIN_ERRORS = (
    ('dualrotor_ros.model.parameters', 'ParameterError'),
    ('dualrotor_ros.model.statics', 'StaticSolveError'),
    ('dualrotor_ros.bag.errors', 'BagError'),
    ('dualrotor_ros.analysis.errors', 'AnalysisError'),
)
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def usage() -> str:
    lines = ['usage: dualrotor <command> [options]', '', 'commands:']
    lines += [f'  {name:<10} {text}' for name, (_, text) in SUBCOMMANDS.items()]
    return '\n'.join(lines)


def is_domain_error(exc: BaseException) -> bool:
    if isinstance(exc, OSError):
        return True
    for module_name, class_name in DOMAIN_ERRORS:
        cls = getattr(sys.modules.get(module_name), class_name, None)
        if cls is not None and isinstance(exc, cls):
            return True
    return False


def error_text(exc: BaseException) -> str:
    """One line for the user."""
    if isinstance(exc, OSError) and exc.strerror:
        where = ' -> '.join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        text = f'{where}: {exc.strerror}' if where else exc.strerror
    else:
        text = str(exc)
    text = ' '.join(text.split())
    if is_domain_error(exc):
        return text or type(exc).__name__
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ('-h', '--help'):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"dualrotor: error: unknown command '{name}' (choose from "
              f"{', '.join(SUBCOMMANDS)}; see dualrotor --help)", file=sys.stderr)
        return EXIT_USAGE
    if os.environ.get('DUALROTOR_DEBUG', '') not in ('', '0'):
        return importlib.import_module(SUBCOMMANDS[name][0]).main(rest) or 0
    try:
        module = importlib.import_module(SUBCOMMANDS[name][0])
        return module.main(rest) or 0
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except Exception as exc:    # the safety net: one line, never a traceback
        print(f'dualrotor {name}: error: {error_text(exc)}', file=sys.stderr)
        return EXIT_ERROR


if __name__ == '__main__':
    sys.exit(main())
