"""C code generation + gcc for CasADi functions and our own C, cached on disk by a hash of what
defines them.

Compiling generated code can take a minute, so it is done once per problem: the shared object
is stored as <cache_dir>/<name>_<hash>.so, where the hash covers the problem settings, the model
parameters, the source of the modules that build the problem, the CasADi version, the compiler
flags and the host CPU. A warm start only loads the file (well under a second).
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import logging
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Callable

import casadi as ca

_log = logging.getLogger(__name__)


def cache_key(settings: dict, source_files: list[str]) -> str:
    """Hex digest of the settings (JSON-able), the given source files, the toolchain and the
    host CPU (code built with -march=native must not be loaded on another CPU from a shared
    cache directory)."""
    h = hashlib.sha256()
    h.update(json.dumps(settings, sort_keys=True, default=str).encode())
    for path in sorted(source_files):
        h.update(Path(path).read_bytes())
    h.update(ca.__version__.encode())
    h.update(_casadi_dir().encode())
    h.update(_host_cpu().encode())
    return h.hexdigest()[:20]


def _host_cpu() -> str:
    """The CPU model and its instruction-set flags (Linux /proc/cpuinfo; else the platform)."""
    try:
        lines = Path('/proc/cpuinfo').read_text().splitlines()
    except OSError:
        return platform.machine() + platform.processor()
    keep = [ln for ln in lines if ln.split(':')[0].strip() in ('model name', 'flags')]
    return '\n'.join(sorted(set(keep)))


def load_or_build(name: str, key: str, cache_dir: Path, build: Callable[[], ca.Function],
                  flags: tuple = ('-O2',)) -> tuple[ca.Function, bool]:
    """The compiled CasADi function `name` for `key`: loaded from the cache, or built with
    `build()`, generated, compiled and stored. Returns (function, built_now)."""
    functions, built = load_or_build_many(name, [name], key, cache_dir, lambda: [build()],
                                          flags)
    return functions[name], built


def load_or_build_many(library: str, names: list[str], key: str, cache_dir: Path,
                       build: Callable[[], list[ca.Function]],
                       flags: tuple = ('-O2',)) -> tuple[dict[str, ca.Function], bool]:
    """The compiled CasADi functions `names` for `key`, all in one shared object (one gcc
    run) <cache_dir>/<library>_<key>.so: loaded, or built with `build()` (the functions of
    those names), generated, compiled and stored. Returns ({name: function}, built_now)."""
    so_path = Path(cache_dir) / f'{library}_{key}.so'
    if so_path.is_file():
        try:
            return {n: ca.external(n, str(so_path)) for n in names}, False
        except RuntimeError as exc:   # e.g. truncated file: rebuild it
            _log.warning('cached %s unusable (%s); rebuilding', so_path, exc)

    def generate(tmp: str) -> Path:
        c_file = Path(tmp) / f'{library}.c'
        gen = ca.CodeGenerator(c_file.name, {'with_header': False})
        for function in build():
            gen.add(function)
        gen.generate(tmp + os.sep)
        return c_file

    _compile(so_path, generate, flags, ())
    return {n: ca.external(n, str(so_path)) for n in names}, True


def load_or_build_library(name: str, key: str, cache_dir: Path, source: Path,
                          flags: tuple = ('-O2',),
                          headers: dict | None = None) -> tuple[ctypes.CDLL, bool]:
    """A hand-written C file linked against CasADi's hpipm/blasfeo, compiled once into the cache
    (<cache_dir>/<name>_<key>.so; the key should cover the source and the headers) and loaded.
    `headers` ({file name: text}) are generated headers written next to the source in the
    build directory. A cached file that does not load (e.g. truncated) is rebuilt. Returns
    (library, built_now)."""
    so_path = Path(cache_dir) / f'{name}_{key}.so'
    if so_path.is_file():
        try:
            return ctypes.CDLL(str(so_path)), False
        except OSError as exc:
            _log.warning('cached %s unusable (%s); rebuilding', so_path, exc)

    def write(tmp: str) -> Path:
        c_file = Path(tmp) / Path(source).name
        c_file.write_text(Path(source).read_text())
        for header, text in (headers or {}).items():
            (Path(tmp) / header).write_text(text)
        return c_file

    _compile(so_path, write, flags, ('-lhpipm', '-lblasfeo', '-lm'))
    return ctypes.CDLL(str(so_path)), True


def _compile(so_path: Path, write_source: Callable[[str], Path], flags: tuple,
             libraries: tuple) -> None:
    """gcc the C file that write_source(tmp_dir) returns into so_path, atomically, with CasADi's
    include and library directories (hpipm, blasfeo)."""
    if shutil.which('gcc') is None:
        raise RuntimeError('compiled NMPC needs gcc on PATH (or use NmpcConfig(compiled=False))')
    so_path.parent.mkdir(parents=True, exist_ok=True)
    _log.warning('building compiled NMPC part %s in %s (once per problem set-up)',
                 so_path.name, so_path.parent)
    start = time.monotonic()
    with tempfile.TemporaryDirectory(dir=so_path.parent, prefix='build_') as tmp:
        c_file = write_source(tmp)
        tmp_so = Path(tmp) / so_path.name
        cdir = _casadi_dir()
        cmd = ['gcc', *flags, '-fPIC', '-shared', str(c_file), '-o', str(tmp_so),
               f'-I{cdir}/include', f'-L{cdir}', *libraries, f'-Wl,-rpath,{cdir}']
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f'gcc failed ({" ".join(cmd)}):\n{run.stderr[-4000:]}')
        os.replace(tmp_so, so_path)     # atomic: a concurrent build never sees a partial file
    _log.warning('built %s in %.1f s', so_path.name, time.monotonic() - start)


def _casadi_dir() -> str:
    """CasADi's install directory: hpipm/blasfeo headers (include/) and libraries."""
    return os.path.dirname(ca.__file__)
