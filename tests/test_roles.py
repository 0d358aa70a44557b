"""Every node sends only what the DBC says it transmits, and the protocol's words come from the DBC."""

import json

import cantools
import pytest
from helpers import PAPER, run_rig

from hilrig.protocol import DBC_PATH
from hilrig.protocol.generate import OUT, render
from hilrig.protocol.vocabulary import MessageId, RunControlCommand

#: Each node's report, and the DBC node it plays.
NODES = {"plant.json": "PLANT", "controller.json": "CONTROLLER", "conductor.json": "CONDUCTOR"}


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    from helpers import udp_bus_config

    d = tmp_path_factory.mktemp("roles")
    r = run_rig(PAPER, "lockstep", udp_bus_config(d), d / "run", "--duration", "3", "--no-monitor")
    assert r.returncode == 0, r.stdout + r.stderr
    return d / "run"


def test_every_node_transmits_only_what_the_dbc_names_it_the_sender_of(lockstep_run):
    db = cantools.database.load_file(str(DBC_PATH), strict=True)
    senders = {m.name: set(m.senders) for m in db.messages}
    for report, node in NODES.items():
        sent = json.loads((lockstep_run / report).read_text())["sent"]
        assert sent, f"{report}: no transmit log"
        wrong = {name: sorted(senders[name]) for name in sent if node not in senders[name]}
        assert wrong == {}, f"{node} sent messages the DBC gives to other nodes: {wrong}"


def test_the_emulator_sends_no_reference_and_arms_nothing(lockstep_run):
    sent = json.loads((lockstep_run / "plant.json").read_text())["sent"]
    assert "Reference" not in sent and "RunControl" not in sent
    conductor = json.loads((lockstep_run / "conductor.json").read_text())["sent"]
    assert conductor["Reference"] == 300  # one per step, sent ahead
    assert conductor["RunControl"] == 3  # ARM, START, STOP


def test_every_message_has_one_sender_or_is_unprotected_on_purpose():
    db = cantools.database.load_file(str(DBC_PATH), strict=True)
    for m in db.messages:
        protected = any(s.name == "CRC" for s in m.signals)
        if len(m.senders) > 1:
            # Several senders sharing one E2E counter would read each other's frames as REPEATED.
            assert not protected and not any(s.name == "Counter" for s in m.signals), m.name
            assert "Unprotected on purpose" in (m.comment or ""), m.name


def test_cyclic_messages_state_their_cycle_time_in_the_dbc():
    db = cantools.database.load_file(str(DBC_PATH), strict=True)
    for m in db.messages:
        send_type = m.dbc.attributes["GenMsgSendType"].value if "GenMsgSendType" in m.dbc.attributes else "Cyclic"
        assert (m.cycle_time is not None) == (send_type == "Cyclic"), m.name


def test_the_vocabulary_module_is_generated_from_the_current_dbc():
    assert OUT.read_text() == render(), "stale: run `python -m hilrig.protocol.generate`"
    db = cantools.database.load_file(str(DBC_PATH), strict=True)
    assert {m.name: m.frame_id for m in db.messages} == {m.name: int(m) for m in MessageId}
    choices = db.get_message_by_name("RunControl").get_signal_by_name("Command").choices
    assert {str(v): int(k) for k, v in choices.items()} == {c.name: int(c) for c in RunControlCommand}
