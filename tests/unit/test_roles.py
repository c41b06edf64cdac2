"""Credentials, exposure and the role table (runtime/access.py, racecar/security/credentials.py)."""
from __future__ import annotations

import base64
import json
import stat

import pytest
import zenoh

from racecar.security.credentials import CONTAINER_DIR, init
from runtime import keys
from runtime.access import (
    DICTIONARY_FILE,
    MONITOR,
    OPERATOR,
    REPLAY,
    ROLES,
    ROS2_BRIDGE,
    SERVICES,
    CredentialsError,
    check_exposure,
    client_credentials,
    fleet_acl,
    fleet_user,
    grants,
    is_loopback,
    router_acl,
    router_auth,
)


def test_init_writes_a_private_credential_per_role_and_refuses_to_overwrite(tmp_path):
    directory = tmp_path / "creds"
    init(directory)
    assert stat.S_IMODE(directory.stat().st_mode) == 0o700
    for path in directory.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    passwords = {role: client_credentials(str(directory), role)[0]["password"] for role in ROLES}
    assert len(set(passwords.values())) == len(ROLES)  # one secret each
    assert router_auth(str(directory))["dictionary_file"].endswith("users.txt")
    with pytest.raises(FileExistsError):
        init(directory)
    init(directory, force=True)
    assert client_credentials(str(directory), OPERATOR)[0]["password"] != passwords[OPERATOR]


def test_a_single_role_file_is_a_credential_too(tmp_path):
    init(tmp_path)
    assert client_credentials(str(tmp_path / "operator.json5"), "ignored")[0]["user"] == OPERATOR


@pytest.mark.parametrize("text", ["", "{", json.dumps({"transport": {}}),
                                  json.dumps({"transport": {"auth": {"usrpwd": {"user": "", "password": "x"}}}})])
def test_malformed_credentials_are_a_clear_error(tmp_path, text):
    path = tmp_path / "operator.json5"
    path.write_text(text)
    with pytest.raises(CredentialsError, match="operator.json5"):
        client_credentials(str(path), OPERATOR)[0]


def test_a_missing_credential_says_how_to_make_one(tmp_path):
    with pytest.raises(CredentialsError, match="racecar credentials init"):
        client_credentials(str(tmp_path), OPERATOR)[0]
    with pytest.raises(CredentialsError, match="racecar credentials init"):
        router_auth(str(tmp_path))


@pytest.mark.parametrize("endpoint, loopback", [("tcp/127.0.0.1:7447", True), ("tcp/127.0.0.2:7447", True),
                                                ("tcp/localhost:7447", True), ("tcp/[::1]:7447", True),
                                                ("tcp/0.0.0.0:7447", False), ("tcp/10.0.0.1:7447", False),
                                                ("tcp/[::]:7447", False), ("tcp/car.local:7447", False),
                                                ("tls/192.168.1.5:7447", False)])
def test_loopback_endpoints(endpoint, loopback):
    assert is_loopback(endpoint) is loopback


def test_listening_beyond_loopback_needs_credentials():
    check_exposure(("tcp/127.0.0.1:7447",), None)
    check_exposure(("tcp/0.0.0.0:7447",), "/some/dir")
    with pytest.raises(CredentialsError, match="racecar credentials init"):
        check_exposure(("tcp/127.0.0.1:7447", "tcp/0.0.0.0:7447"), None)


def test_only_the_mux_the_operator_and_the_service_itself_publish_drive_commands():
    table = grants()
    drivers = {role: {k for k in g.publishes if k.startswith("drive/")} for role, g in table.items()}
    assert drivers == {"sim": set(), "perception": set(), "wall_follower": {keys.DRIVE_NAV},
                       "safety": {keys.DRIVE_SAFETY}, "mux": {keys.DRIVE_OUT}, OPERATOR: {keys.DRIVE_TELEOP},
                       MONITOR: set(), ROS2_BRIDGE: set(), REPLAY: set()}
    assert not table[MONITOR].publishes and not table[MONITOR].answers


def test_every_published_key_has_exactly_its_publisher_role():
    table = grants()
    for info in keys.KEYS:
        if info.message is None or "{" in info.key or "queryable" in info.publisher:
            continue
        if info.key == keys.ROUTER_HEALTH:  # the router's own session: inside the router, not a client it admits
            continue
        owners = {role for role, g in table.items() if info.key in g.publishes}
        expected = {OPERATOR} if info.key == keys.DRIVE_TELEOP else {info.publisher.split()[0]}
        if info.key in (keys.SCAN, keys.ODOM, keys.CLOCK):  # the bridge in the sim's place, or a replay
            expected |= {ROS2_BRIDGE, REPLAY}
        if info.key == keys.SIM_STATE:  # the recorded ground truth, replayed for the views
            expected |= {REPLAY}
        assert owners == expected, info.key


def test_the_acl_denies_by_default_and_scopes_to_the_namespace():
    acl = router_acl("car1")
    assert acl["default_permission"] == "deny"
    assert {s["id"] for s in acl["subjects"]} == set(ROLES)
    exprs = {e for rule in acl["rules"] for e in rule["key_exprs"]}
    assert all(e.startswith("car1/") for e in exprs)
    assert "car1/health/sim" in exprs and "car1/alive/*" in exprs
    assert set(SERVICES) < set(ROLES)


def test_tls_credentials_carry_a_ca_that_signed_the_routers_certificate(tmp_path):
    x509 = pytest.importorskip("cryptography.x509")
    from cryptography.hazmat.primitives.asymmetric import ec

    init(tmp_path, tls_hosts=("10.0.0.1", "car.local"))
    for name in ("ca.key", "router.key", "ca.pem", "router.pem"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o600
    ca = x509.load_pem_x509_certificate((tmp_path / "ca.pem").read_bytes())
    router = x509.load_pem_x509_certificate((tmp_path / "router.pem").read_bytes())
    ca.public_key().verify(router.signature, router.tbs_certificate_bytes, ec.ECDSA(router.signature_hash_algorithm))
    assert router.issuer == ca.subject != router.subject  # not its own CA: Zenoh refuses that
    names = router.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert {str(n.value) for n in names} == {"10.0.0.1", "car.local", "localhost", "127.0.0.1"}
    tls = client_credentials(str(tmp_path), OPERATOR)[1]
    assert base64.b64decode(tls["root_ca_certificate_base64"]) == (tmp_path / "ca.pem").read_bytes()


def test_the_compose_routers_config_is_a_valid_zenoh_config_with_the_roles(tmp_path):
    init(tmp_path, namespace="car1")
    path = tmp_path / "zenohd.json5"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    zenoh.Config.from_file(str(path))  # zenohd's own schema: a typo in a key or a message kind fails here
    config = json.loads(path.read_text())
    assert config["transport"]["auth"]["usrpwd"]["dictionary_file"] == f"{CONTAINER_DIR}/{DICTIONARY_FILE}"
    assert config["access_control"] == router_acl("car1")
    assert config["transport"]["auth"]["usrpwd"]["password"] == router_auth(str(tmp_path))["password"]


def test_a_fleets_acl_scopes_each_cars_roles_to_its_name_and_the_sim_to_every_car():
    acl = fleet_acl(("car1", "car2"))
    by_id = {r["id"]: r for r in acl["rules"]}
    assert {s["id"] for s in acl["subjects"]} == {"sim", OPERATOR, MONITOR} | {
        fleet_user(car, role) for car in ("car1", "car2") for role in (*ROLES, "router") if role != "sim"}
    sim = by_id["sim publishes"]["key_exprs"]
    assert {"car1/scan", "car2/scan", "sim/fleet", "car1/sim/status"} <= set(sim)
    own = by_id["car1.perception publishes"]["key_exprs"]
    assert "car1/perception/wall" in own and all(k.startswith("car1/") for k in own)
    asks = by_id["car1.operator queries"]["key_exprs"]
    assert asks and all(k.startswith("car1/") for k in asks)
    assert {"car1/drive/teleop", "car2/drive/teleop"} <= set(by_id["operator publishes"]["key_exprs"])
    assert acl["default_permission"] == "deny"
    assert by_id["car1.router carries car1"]["key_exprs"] == ["car1/**"]  # a car's own router: its keys only
