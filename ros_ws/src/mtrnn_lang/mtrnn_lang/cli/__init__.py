"""`mtrnn-lang`: one console script, one module per subcommand.

Subcommands register under the ``mtrnn_lang.commands`` entry-point group; each
module has a one-line docstring (its help), ``add_arguments(parser)`` and
``run(args) -> int``.
"""
from __future__ import annotations

import argparse
import os
import sys
from importlib.metadata import entry_points

from icub_sim_bridge.node_main import localhost_only

EPILOG = """workflow: record demonstrations -> train SOMs and MTRNN -> evaluate -> paper.
Run `mtrnn-lang COMMAND --help` for one command. ROS_AUTOMATIC_DISCOVERY_RANGE
defaults to LOCALHOST; set ROS_DOMAIN_ID to keep graphs apart."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='mtrnn-lang', epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Teach a simulated iCub verb-noun commands with a Multiple Timescale RNN '
                    '(Zhong et al., "Sensorimotor Input as a Language Generalisation Tool").')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for ep in sorted(entry_points(group='mtrnn_lang.commands'), key=lambda e: e.name):
        module = ep.load()
        doc = (module.__doc__ or '').strip().splitlines()
        summary = doc[0] if doc else ''
        p = sub.add_parser(ep.name, help=summary, description='\n'.join(doc),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def options(command, **given) -> argparse.Namespace:
    """The arguments of subcommand module ``command`` for calling its ``run`` from Python: every option at its
    command-line default, then ``given`` (by destination name; an unknown name is a TypeError). A caller that
    spelled the Namespace out by hand would break on the next option the command gains."""
    parser = argparse.ArgumentParser(add_help=False)
    command.add_arguments(parser)
    known = {action.dest for action in parser._actions}
    unknown = sorted(set(given) - known)
    if unknown:
        raise TypeError(f'{command.__name__} has no option {", ".join(unknown)}')
    args = argparse.Namespace(**{action.dest: action.default for action in parser._actions})
    missing = [a.dest for a in parser._actions if a.required and a.dest not in given]
    if missing:
        raise TypeError(f'{command.__name__} needs {", ".join(missing)}')
    vars(args).update(given)
    return args


def main(argv: list[str] | None = None) -> int:
    localhost_only()
    # OpenMP threads that spin long while they wait make PyTorch many times slower when another process
    # (the simulator, a second training) holds a core; threads that sleep at once (OMP_WAIT_POLICY=PASSIVE)
    # make the bf16 training pass, a thousand short products per minibatch, twice as slow. A short spin
    # (10k turns, a few microseconds) measured best in both cases (bf16 epoch 0.44 s alone, 1.14 s with
    # both cores busy; passive 0.86 s and 1.76 s).
    if 'OMP_WAIT_POLICY' not in os.environ:
        os.environ.setdefault('GOMP_SPINCOUNT', '10000')
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
