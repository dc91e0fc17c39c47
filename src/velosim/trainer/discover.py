"""Finding trainers: mDNS for Direct Connect, a Bluetooth scan for the FTMS service.

Direct Connect trainers advertise ``_wahoo-fitness-tnp._tcp`` by mDNS: the SRV record gives
the TCP port (36866 by default), the TXT record ``serial-number``, ``mac-address`` and
``ble-service-uuids`` (the 16-bit UUIDs of the services offered, FTMS being 0x1826). Both
zeroconf (mDNS) and bleak (Bluetooth) belong to the optional extra ``velosim[trainer]``;
without them the functions here say so in one line.
"""

from __future__ import annotations

import asyncio
import socket
import time

from velosim.errors import VelosimError
from velosim.trainer import gatt
from velosim.trainer.dircon import MDNS_SERVICE

ZEROCONF_MESSAGE = ("finding Direct Connect trainers by mDNS needs the optional extra: "
                    "pip install 'velosim[trainer]' (zeroconf)")


def require_zeroconf():
    """The ``zeroconf`` module, or a one-line VelosimError naming the extra."""
    try:
        import zeroconf
    except ImportError:
        raise VelosimError(ZEROCONF_MESSAGE) from None
    return zeroconf


def _addresses(host: str) -> list[bytes]:
    if host not in ("", "0.0.0.0"):
        return [socket.inet_aton(socket.gethostbyname(host))]
    import ifaddr

    out = []
    for adapter in ifaddr.get_adapters():
        for ip in adapter.ips:
            if isinstance(ip.ip, str) and not ip.ip.startswith("127."):
                out.append(socket.inet_aton(ip.ip))
    return out or [socket.inet_aton("127.0.0.1")]


def service_info(name: str, host: str, port: int, serial: str = "velosim-0001",
                 mac: str = "00:00:00:00:00:00"):
    """The zeroconf ``ServiceInfo`` a Direct Connect trainer publishes."""
    zeroconf = require_zeroconf()
    return zeroconf.ServiceInfo(
        MDNS_SERVICE, f"{name}.{MDNS_SERVICE}", port=int(port), addresses=_addresses(host),
        properties={"serial-number": serial, "mac-address": mac,
                    "ble-service-uuids": f"0x{gatt.FITNESS_MACHINE_SERVICE:04X}"},
        server=f"{socket.gethostname()}.local.")


def describe_service(info) -> dict[str, object]:
    """One found Direct Connect service as a row: name, url, serial, services."""
    props = {k.decode(errors="replace") if isinstance(k, bytes) else str(k):
             (v.decode(errors="replace") if isinstance(v, bytes) else v)
             for k, v in (info.properties or {}).items()}
    addresses = [socket.inet_ntoa(a) for a in info.addresses if len(a) == 4]
    host = addresses[0] if addresses else (info.server or "").rstrip(".")
    uuids = [u.strip() for u in str(props.get("ble-service-uuids") or "").split(",") if u.strip()]
    ftms = any(u.lower().replace("0x", "") == f"{gatt.FITNESS_MACHINE_SERVICE:04x}"
               for u in uuids)
    return {"transport": "dircon", "name": info.name.removesuffix("." + MDNS_SERVICE),
            "url": f"dircon://{host}:{info.port}", "serial": props.get("serial-number"),
            "services": uuids, "ftms": ftms}


def find_dircon(timeout: float = 3.0) -> list[dict[str, object]]:
    """Direct Connect trainers answering mDNS within ``timeout`` seconds."""
    zeroconf = require_zeroconf()
    zc = zeroconf.Zeroconf()
    found: dict[str, dict] = {}
    names: set[str] = set()

    def on_change(zeroconf, service_type, name, state_change) -> None:
        names.add(name)

    try:
        zeroconf.ServiceBrowser(zc, MDNS_SERVICE, handlers=[on_change])
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            time.sleep(0.1)
        for name in sorted(names):
            info = zc.get_service_info(MDNS_SERVICE, name, timeout=1000)
            if info is not None:
                found[name] = describe_service(info)
    finally:
        zc.close()
    return list(found.values())


def find_ble(timeout: float = 5.0) -> list[dict[str, object]]:
    """Bluetooth devices advertising the Fitness Machine Service (0x1826)."""
    from velosim.trainer.ble_client import bluetooth_failure, require_bleak

    bleak = require_bleak()
    ftms = str(gatt.full_uuid(gatt.FITNESS_MACHINE_SERVICE))

    async def scan():
        return await bleak.BleakScanner.discover(timeout=timeout, return_adv=True,
                                                 service_uuids=[ftms])

    try:
        devices = asyncio.run(scan())
    except Exception as exc:  # no adapter, no permission, no D-Bus
        raise VelosimError(f"no Bluetooth scan: {bluetooth_failure(exc)}") from None
    return [{"transport": "ble", "name": adv.local_name or dev.name or "?",
             "url": f"ble://{dev.address}", "rssi": adv.rssi, "ftms": True}
            for dev, adv in devices.values()]
