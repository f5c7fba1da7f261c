"""The functions a standard FMI header declares for an FMU to export, read from the header that
fmpy ships (its `FMI2_Export fmi2NameTYPE fmi2Name;` lines), so that a check covers every
function of the standard without a hand-typed list that could miss one.

As a program (`python fmi_header.py fmi2Functions.h`): prints one X-macro line
`FMI_FUNCTION(name)` per function, the list the C ABI check (tests/c) is compiled with.
"""
import pathlib
import re
import sys

import fmpy

HEADERS = pathlib.Path(fmpy.__file__).parent / "c-code"
_EXPORT = re.compile(r"^[ \t]*FMI[0-9]_Export[ \t]+(\w+)TYPE[ \t]+(\w+)[ \t]*;", re.MULTILINE)


def exported_functions(header: str) -> list[str]:
    """The names of the functions `header` (a file of fmpy's c-code folder) declares exported,
    in the header's order. A declaration whose type does not name its function is refused."""
    path = HEADERS / header
    pairs = _EXPORT.findall(path.read_text())
    odd = [f"{t}TYPE {n}" for t, n in pairs if t != n]
    if odd or not pairs:
        raise ValueError(f"{path}: no export declarations found, or some not of the form fmiXNameTYPE fmiXName: {odd}")
    return [n for _, n in pairs]


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: fmi_header.py <header in fmpy's c-code folder, e.g. fmi2Functions.h>")
    for name in exported_functions(sys.argv[1]):
        print(f"FMI_FUNCTION({name})")
