"""Bad configuration gets one clear message naming the file, the key and what is allowed."""

import subprocess
import sys

import pytest
import yaml

from firmware_model import ConfigError, load_controller
from hilrig.bus import check_options, load_bus_config
from hilrig.campaign.spec import load_campaign
from hilrig.campaign.tune import load_tuning
from hilrig.paths import CONFIG_DIR
from hilrig.protocol.binding import load_binding
from hilrig.scenario import load_scenario


def write(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_unknown_key_is_named_with_the_file(tmp_path):
    p = write(tmp_path, "type: enhanced_mfac\nzetta: 0.5\n")
    with pytest.raises(ConfigError) as e:
        load_controller(p)
    msg = str(e.value)
    assert str(p) in msg and "unknown key 'zetta'" in msg and "zeta" in msg


def test_negative_mu(tmp_path):
    p = write(tmp_path, "type: baseline_mfac\nmu: -0.1\n")
    with pytest.raises(ConfigError, match=r"key 'mu': Input should be greater than 0 \(got -0.1\)"):
        load_controller(p)


@pytest.mark.parametrize("zeta", [1.0, -0.1, 1.5])
def test_zeta_outside_unit_interval(tmp_path, zeta):
    p = write(tmp_path, f"type: enhanced_mfac\nzeta: {zeta}\n")
    with pytest.raises(ConfigError, match=r"key 'zeta': Input should be (less than 1|greater than or equal to 0)"):
        load_controller(p)


def test_wrong_type(tmp_path):
    p = write(tmp_path, "type: pid\nkp: fast\n")
    with pytest.raises(ConfigError, match=r"key 'kp': Input should be a valid number.*'fast'"):
        load_controller(p)


def test_unknown_controller_type_lists_the_known_ones(tmp_path):
    p = write(tmp_path, "type: lqr\n")
    with pytest.raises(ConfigError, match=r"key 'type': unknown controller type 'lqr'; known types: baseline_mfac"):
        load_controller(p)


def test_missing_type_key():
    with pytest.raises(ConfigError, match="missing required key 'type'"):
        load_controller({"mu": 1.0})


def test_invalid_yaml_gives_the_line(tmp_path):
    p = write(tmp_path, "type: pid\nkp: [1, 2\n")
    with pytest.raises(ConfigError, match=r"invalid YAML at line \d+"):
        load_controller(p)


def test_missing_file():
    with pytest.raises(ConfigError, match=r"nope\.yaml: file not found"):
        load_controller("nope.yaml")


def test_limits_and_trim_are_checked_together():
    with pytest.raises(ConfigError, match=r"trim 40.0 must lie inside output_limits"):
        load_controller({"type": "pid", "trim": 40.0})


def test_scenario_nested_key_is_named_in_full(tmp_path):
    p = write(tmp_path, "plant: {k1: -1.0, kk2: 3}\n", "s.yaml")
    with pytest.raises(ConfigError, match=r"unknown key 'plant.kk2'"):
        load_scenario(p)
    p = write(tmp_path, "disturbance: [{type: wind}]\n", "s2.yaml")
    with pytest.raises(ConfigError, match=r"disturbance.0.*'wind'.*paper_eq25"):
        load_scenario(p)


BUNDLED = sorted((CONFIG_DIR).glob("**/*.yaml"))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: str(p.relative_to(CONFIG_DIR)))
def test_every_bundled_config_loads(path):
    """Each YAML that ships with hilrig, and each the docs tell users to copy, is valid."""
    kind = path.relative_to(CONFIG_DIR).parts[0]
    loaders = {
        "scenarios": load_scenario,
        "controllers": load_controller,
        "buses": load_bus_config,
        "campaigns": load_campaign,
        "tuning": load_tuning,
        "bindings": load_binding,
    }
    assert kind in loaders, f"no loader for configs/{kind}/: add one here"
    loaders[kind](path)


def test_a_bus_option_that_is_not_its_interfaces_is_named_with_the_known_ones(tmp_path):
    # udp_loopback names every option it takes: a typo is an error, through the command line as a user meets it.
    bad = tmp_path / "bus.yaml"
    bad.write_text(yaml.safe_dump({"interface": "udp_loopback", "channel": "239.74.163.9", "options": {"prot": 43200}}))
    r = subprocess.run(
        [sys.executable, "-m", "hilrig", "doctor", "--bus", str(bad)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "'prot' not an option of udp_loopback" in r.stderr and "port" in r.stderr, r.stderr
    # Set by hilrig itself, on any interface.
    own = {"interface": "pcan", "channel": "PCAN_USBBUS1", "options": {"receive_own_messages": True}}
    bad.write_text(yaml.safe_dump(own))
    with pytest.raises(ConfigError, match="'receive_own_messages': hilrig sets it itself"):
        load_bus_config(bad)
    # A vendor driver takes keywords it does not name: a warning that names the known ones.
    bad.write_text(yaml.safe_dump({"interface": "pcan", "channel": "PCAN_USBBUS1", "options": {"stat": "x"}}))
    (warning,) = check_options(load_bus_config(bad), "bus.yaml")
    assert "'stat' not an option of pcan" in warning and "state" in warning, warning
