"""xacro expansion through the ``xacro`` package's Python API.

The top-level file is screened like any XML (:mod:`mapyard.robot._xml`) before xacro sees it, and
the expanded URDF is screened again by the URDF reader. ``$(find pkg)`` resolves to a directory
named ``pkg`` in (or equal to) one of the package paths instead of xacro's ament index lookup.

xacro keeps its state in module globals (file stack, substitution arguments) and evaluates
``${...}`` expressions with restricted builtins, so calls are serialised by a lock here, and a xacro
file is code: expand only files you trust (its ``<xacro:include>`` and ``load_yaml`` read other
files, and ``$(env ...)`` reads environment variables). Plain URDF and SRDL need none of this.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import xacro
from xacro import substitution_args

from mapyard.errors import RobotModelError
from mapyard.robot._xml import DEFAULT_MAX_BYTES, parse_xml, read_limited

XACRO_NAMESPACES = frozenset(
    {"http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro", "http://wiki.ros.org/xacro"}
)

# xacro's module-level state is not thread-safe; this lock is the one piece of shared state here.
_XACRO_LOCK = threading.Lock()


def _package_finder(package_paths: Sequence[str | Path]) -> Callable[[str], str]:
    def find(package: str) -> str:
        for root in map(Path, package_paths):
            for candidate in (root / package, root):
                if candidate.name == package and candidate.is_dir():
                    return str(candidate)
        raise substitution_args.SubstitutionException(
            f"$(find {package}): no directory {package!r} in the package paths "
            f"{[str(p) for p in package_paths]}"
        )

    return find


@contextmanager
def _find_through(package_paths: Sequence[str | Path]) -> Iterator[None]:
    find = _package_finder(package_paths)
    symbols = substitution_args._eval_dict  # the names $(eval ...) sees
    saved_function, saved_symbol = substitution_args._eval_find, symbols.get("find")
    substitution_args._eval_find = find
    symbols["find"] = find
    try:
        yield
    finally:
        substitution_args._eval_find = saved_function
        if saved_symbol is None:
            symbols.pop("find", None)
        else:
            symbols["find"] = saved_symbol


def expand_xacro(
    path: str | Path,
    *,
    mappings: Mapping[str, str] | None = None,
    package_paths: Sequence[str | Path] = (),
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> str:
    """Expand a xacro file into URDF text.

    Args:
        path: the ``.xacro`` file.
        mappings: xacro arguments (``name:=value`` on xacro's command line).
        package_paths: directories where ``$(find pkg)`` looks for ``pkg``.
        max_bytes: size limit of the input file.

    Raises:
        RobotModelError: hostile XML, or any xacro error (message names the file).
    """
    p = Path(path)
    parse_xml(read_limited(p, max_bytes), str(p), max_bytes=max_bytes)
    with _XACRO_LOCK, _find_through(package_paths):
        try:
            document = xacro.process_file(str(p), mappings=dict(mappings or {}), verbosity=0)
            text: str = document.toxml()
        except Exception as exc:  # xacro evaluates expressions: any exception is the file's fault
            raise RobotModelError(f"{p}: xacro failed: {type(exc).__name__}: {exc}") from None
    return text
