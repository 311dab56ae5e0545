"""``fwds param list|get|set|dump NODE [NAME [VALUE]]``: a running node's parameters, as
``ros2 param`` shows and sets them (through the node's standard parameter services, so a
full ROS install's ``ros2 param`` sees the same).

``list`` prints the node's parameter names, ``get NAME`` one value, ``dump`` all of them as a
parameters file (``NODE: {ros__parameters: {...}}``), ``set NAME VALUE`` sets one, VALUE read
as YAML as ``ros2 param set`` reads it. A controller's ``slot.distance`` (m) and
``slot.bearing`` (rad) may be set while it runs: the slot moves there within the scenario's
transition limits; every other parameter is read-only. A value the node refuses exits 2 with
its reason; a node that does not answer in ``--timeout`` seconds exits 1. The environment is
checked confined to loopback, as for ``fwds run``.
"""

from __future__ import annotations

import argparse

from fwds_bringup.verbs.common import EXIT_OK, domain_id, positive

HELP = "list, get, set or dump a running node's parameters"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", required=True,
                                    metavar="{list,get,set,dump}")
    for action, help_text in (("list", "the node's parameter names"),
                              ("get", "one parameter's value"),
                              ("set", "set one parameter (VALUE read as YAML)"),
                              ("dump", "every parameter, as a parameters file")):
        sub = actions.add_parser(action, help=help_text)
        sub.add_argument("node", metavar="NODE", help="the node's name, e.g. "
                         "/controller_follower1")
        if action in ("get", "set"):
            sub.add_argument("name", metavar="NAME", help="the parameter")
        if action == "set":
            sub.add_argument("value", metavar="VALUE", help="its new value")
        sub.add_argument("--domain-id", type=domain_id, metavar="N",
                         help="ROS_DOMAIN_ID (default: the environment's, else 0)")
        sub.add_argument("--timeout", type=positive, default=5.0, metavar="S",
                         help="how long to wait for the node (default: 5)")


def main(args: argparse.Namespace) -> int:
    import yaml

    from fwds_bringup.dds.env import given_domain
    from fwds_bringup.dds.param_client import parameter_session

    with parameter_session(args.node, given_domain(args.domain_id), args.timeout) as node:
        if args.action == "list":
            print("\n".join(node.names()))
        elif args.action == "get":
            print(yaml.safe_dump(node.values([args.name])[args.name]).removesuffix("\n...\n")
                  .rstrip("\n"))
        elif args.action == "set":
            node.set(args.name, args.value)
            print(f"{node.node_name}: {args.name} = {args.value}")
        else:
            names = node.names()
            print(yaml.safe_dump({node.node_name.lstrip("/"): {
                "ros__parameters": node.values(names)}}, sort_keys=False), end="")
    return EXIT_OK
