"""TLS on the bus (racecar credentials init DIR --tls): the router on a tls/
endpoint with its CA-signed certificate; a client checks it against the CA its
role file carries. Without the CA, or in plaintext, no session opens."""
from __future__ import annotations

import json

import pytest

from racecar.security.credentials import init
from racecar.stack.launch import Stack, StackSpec, free_port
from runtime.access import OPERATOR
from runtime.bus import BusConfig, Node

REFUSED_OPEN_S = 2.0

pytest.importorskip("cryptography")


@pytest.fixture(scope="module")
def tls_router(tmp_path_factory):
    credentials = tmp_path_factory.mktemp("credentials")
    init(credentials, force=True, tls_hosts=("car.local",))
    port = free_port()
    stack = Stack(StackSpec(services=(), listen=f"tls/127.0.0.1:{port}", credentials=str(credentials),
                            log_dir=tmp_path_factory.mktemp("logs"))).start()
    try:
        yield port, credentials
    finally:
        assert stack.stop() == {"router": 0}


def open_node(endpoint: str, credential) -> Node:
    return Node("tls_client", BusConfig(connect=(endpoint,), credentials=str(credential), role=OPERATOR,
                                        open_timeout_s=REFUSED_OPEN_S), health=False)


def test_a_client_with_the_ca_opens_a_session_over_tls(tls_router):
    port, credentials = tls_router
    with open_node(f"tls/127.0.0.1:{port}", credentials) as node:
        assert node.session.info.routers_zid()


def test_without_the_ca_or_in_plaintext_no_session_opens(tls_router, tmp_path):
    port, credentials = tls_router
    body = json.loads((credentials / "operator.json5").read_text())
    del body["transport"]["link"]  # the right password, but nothing to check the router against
    bare = tmp_path / "operator.json5"
    bare.write_text(json.dumps(body))
    with pytest.raises(ConnectionError):
        open_node(f"tls/127.0.0.1:{port}", bare)
    with pytest.raises(ConnectionError):
        open_node(f"tcp/127.0.0.1:{port}", credentials)
