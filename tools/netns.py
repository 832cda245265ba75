"""Virtual hosts for tests of nodes on separate computers: Linux network namespaces joined by one
bridge, so DDS really goes over a network link that a test can cut.

Each host is a namespace with `lo` and `eth0` (10.231.0.N/24, a route for its subnet and for
multicast, which Fast DDS discovery uses); the bridge lives in a namespace of its own, so
nothing reaches the machine's real interfaces. Run a process on a host by prefixing its command
with ``hosts.exec_prefix(name)``. Needs root (CAP_NET_ADMIN) and iproute2.
"""
from __future__ import annotations

import os
import shutil
import subprocess

SUBNET = '10.231.0'
MULTICAST = '224.0.0.0/4'


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def unavailable_reason() -> str | None:
    """Why virtual hosts cannot be made here (None when they can)."""
    if shutil.which('ip') is None:
        return 'iproute2 (ip) is not installed'
    if os.geteuid() != 0:
        return 'network namespaces need root'
    probe = f'qnmpc_probe_{os.getpid()}'
    made = _ip('netns', 'add', probe, check=False)
    if made.returncode != 0:
        return f'cannot create a network namespace: {made.stderr.strip()}'
    _ip('netns', 'del', probe, check=False)
    return None


class VirtualHosts:
    """`with VirtualHosts(['sim', 'drone', 'monitor']) as hosts:` -- hosts.address(name),
    hosts.exec_prefix(name), hosts.link_down(name) / link_up(name)."""

    def __init__(self, names: list[str]) -> None:
        self.names = list(names)
        tag = os.getpid() % 100000
        self._ns = {name: f'qnmpc{tag}_{name}' for name in self.names}
        self._switch = f'qnmpc{tag}_switch'

    def address(self, name: str) -> str:
        return f'{SUBNET}.{self.names.index(name) + 1}'

    def namespace(self, name: str) -> str:
        """The network namespace of a host (for `ip netns exec` or the demo's --netns)."""
        return self._ns[name]

    def exec_prefix(self, name: str) -> list[str]:
        return ['ip', 'netns', 'exec', self._ns[name]]

    def __enter__(self) -> 'VirtualHosts':
        try:
            _ip('netns', 'add', self._switch)
            _ip('-n', self._switch, 'link', 'add', 'br0', 'type', 'bridge')
            _ip('-n', self._switch, 'link', 'set', 'br0', 'up')
            for i, name in enumerate(self.names):
                ns, port = self._ns[name], f'p{i}'
                _ip('netns', 'add', ns)
                _ip('link', 'add', port, 'type', 'veth', 'peer', 'name', 'eth0', 'netns', ns)
                _ip('link', 'set', port, 'netns', self._switch)
                _ip('-n', self._switch, 'link', 'set', port, 'master', 'br0')
                _ip('-n', self._switch, 'link', 'set', port, 'up')
                _ip('-n', ns, 'link', 'set', 'lo', 'up')
                _ip('-n', ns, 'addr', 'add', f'{self.address(name)}/24', 'dev', 'eth0')
                self.link_up(name)
        except subprocess.CalledProcessError as exc:
            self.__exit__()
            raise RuntimeError(f'cannot make virtual hosts: {exc.stderr.strip()}') from None
        return self

    def link_down(self, name: str) -> None:
        """Cut the host off the network (its routes go with the link)."""
        _ip('-n', self._ns[name], 'link', 'set', 'eth0', 'down')

    def link_up(self, name: str) -> None:
        """Reconnect the host and restore its multicast route (the subnet route comes back with
        the address)."""
        ns = self._ns[name]
        _ip('-n', ns, 'link', 'set', 'eth0', 'up')
        _ip('-n', ns, 'route', 'replace', MULTICAST, 'dev', 'eth0')

    def __exit__(self, *exc) -> None:
        for ns in [*self._ns.values(), self._switch]:
            _ip('netns', 'del', ns, check=False)
