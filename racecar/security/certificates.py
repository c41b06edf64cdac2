"""TLS for the bus (`racecar credentials init DIR --tls HOST ...`): a private
certificate authority and the router's certificate signed by it (Zenoh
refuses a self-signed certificate used as its own CA), for the router's
`tls/` endpoints. Clients check the router against the CA, which their role
files carry inline, so a copied role file is all a remote operator needs."""
from __future__ import annotations

import datetime
import ipaddress
from pathlib import Path

CA_FILE, CA_KEY_FILE = "ca.pem", "ca.key"
ROUTER_CERT_FILE, ROUTER_KEY_FILE = "router.pem", "router.key"
VALID_DAYS = 825  # the longest server-certificate life browsers accept (CA/Browser Forum), ours too
DEFAULT_HOSTS = ("localhost", "127.0.0.1")  # the car's own services reach the router on loopback


def _name(common_name: str):
    from cryptography import x509
    from cryptography.x509.oid import NameOID
    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "racecar-zenoh"),
                      x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _alt_names(hosts: tuple[str, ...]):
    from cryptography import x509
    names = []
    for host in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return x509.SubjectAlternativeName(names)


def make(hosts: tuple[str, ...]) -> dict[str, bytes]:
    """PEM bytes of a CA (certificate, key) and a router certificate for `hosts` (certificate, key)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec

    now = datetime.datetime.now(datetime.timezone.utc)
    until = now + datetime.timedelta(days=VALID_DAYS)
    ca_key, router_key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder().subject_name(_name("racecar-zenoh CA")).issuer_name(_name("racecar-zenoh CA"))
          .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
          .not_valid_before(now).not_valid_after(until)
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                       content_commitment=False, key_encipherment=False, data_encipherment=False,
                                       key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    router = (x509.CertificateBuilder().subject_name(_name(hosts[0])).issuer_name(ca.subject)
              .public_key(router_key.public_key()).serial_number(x509.random_serial_number())
              .not_valid_before(now).not_valid_after(until)
              .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
              .add_extension(_alt_names(hosts), critical=False)
              .add_extension(x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
              .sign(ca_key, hashes.SHA256()))

    def key_pem(key) -> bytes:
        return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                 serialization.NoEncryption())
    return {CA_FILE: ca.public_bytes(serialization.Encoding.PEM), CA_KEY_FILE: key_pem(ca_key),
            ROUTER_CERT_FILE: router.public_bytes(serialization.Encoding.PEM), ROUTER_KEY_FILE: key_pem(router_key)}


def listen_files(directory: str) -> dict[str, str]:
    """The `transport/link/tls` settings of a router whose certificate and key are in `directory`."""
    return {"listen_certificate": f"{directory}/{ROUTER_CERT_FILE}",
            "listen_private_key": f"{directory}/{ROUTER_KEY_FILE}"}


def router_tls(directory: Path) -> dict | None:
    """The router's `transport/link/tls` section, if the directory has its certificate."""
    if not (directory / ROUTER_CERT_FILE).is_file():
        return None
    return listen_files(str(directory.resolve()))
