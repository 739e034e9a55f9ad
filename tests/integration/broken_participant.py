#!/usr/bin/python3
"""A deliberately broken solid participant: the conformance suite must fail it, naming the case.

    broken_participant.py --bug BUG --coupler ENDPOINT     (or --check SCENE, as any participant)

It is the Python prescribed solid (clients/python/prescribed_solid.py) with exactly one
protocol rule broken, by overriding the one Participant method that implements it:

    wrong-version          Hello announces protocol version 2          -> handshake fails
    ignores-step-order     computes whatever step is requested         -> step-order fails
    wrong-array-size       does not check the size of received arrays  -> array-size fails
    accepts-nan            computes with NaN inputs                    -> non-finite fails
    no-goodbye             exits on Shutdown without Goodbye           -> shutdown fails
    hangs-on-coupler-loss  never notices that the coupler vanished     -> coupler-gone fails
    no-description         --check prints a plan without "description" -> `lbmlsm run` refuses
    exits-1-on-shutdown    exits with code 1 on Shutdown, no Goodbye   -> shutdown fails
                           (used by test_protocol_page.py: the coupler's exit code is the
                           run's verdict, not this participant's)
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "clients", "python"))

from lbmlsm_client import Participant, main  # noqa: E402
from prescribed_solid import PrescribedSolid  # noqa: E402

BUGS = ["wrong-version", "ignores-step-order", "wrong-array-size", "accepts-nan", "no-goodbye",
        "hangs-on-coupler-loss", "exits-1-on-shutdown", "no-description"]


class WrongVersion(Participant):
    protocol_version = 2


class IgnoresStepOrder(Participant):
    def check_step_order(self, request, steps_done):
        pass  # whatever comes is computed


class WrongArraySize(Participant):
    def check_array_sizes(self, request):
        pass  # the solver then computes with whatever arrived


class AcceptsNan(Participant):
    def check_finite_values(self, request):
        pass


class NoGoodbye(Participant):
    def send_goodbye(self, steps):
        pass  # and exits 0 as if all was well


class Exits1OnShutdown(Participant):
    def send_goodbye(self, steps):
        sys.stderr.flush()
        os._exit(1)


class HangsOnCouplerLoss(Participant):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, detect_disconnect=False, **kwargs)


PARTICIPANTS = dict(zip(BUGS, [WrongVersion, IgnoresStepOrder, WrongArraySize, AcceptsNan,
                               NoGoodbye, HangsOnCouplerLoss, Exits1OnShutdown, Participant]))


class BrokenSolid(PrescribedSolid):
    """The Python prescribed solid with one protocol rule broken (--bug); for testing the
conformance suite only."""

    name = "broken_participant"

    @staticmethod
    def add_arguments(parser):
        parser.add_argument("--bug", required=True, choices=BUGS)

    def __init__(self, args):
        super().__init__(args)
        self.bug = args.bug if args is not None else None
        if args is not None:
            self.participant_class = PARTICIPANTS[args.bug]

    def check(self, scenario):
        plan = super().check(scenario)
        if self.bug == "no-description":
            del plan["description"]
        return plan


if __name__ == "__main__":
    sys.exit(main(BrokenSolid))
