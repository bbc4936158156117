"""A griffe extension for the API pages, loaded by mkdocs.yml (`extensions:` of the
mkdocstrings handler). Two jobs:

- a parameter whose default is a name in `basinjax.defaults`
  (`seeds=defaults.CONTINUATION_SEEDS`) shows its value instead (`seeds=16`), so a
  reader sees the number without opening defaults.md;
- a docstring's `**Arguments:**` list (the equinox-style bullets basinjax writes,
  "- `name`: what it is") becomes a Google "Args:" section, which mkdocstrings renders
  as a parameter table with each parameter's type and default. A bullet naming
  several parameters ("- `survival`, `survival_time`: ...") is the first one's
  description, the others' rows say "see `survival`"; a bullet of another form, or a
  name that is not a parameter, leaves the bullets as written. A bullet's text is
  joined into one paragraph.
"""

import re
import runpy
from pathlib import Path

import griffe

_VALUES = runpy.run_path(str(Path(__file__).parents[1] / "basinjax" / "defaults.py"))
_BLOCK = re.compile(r"^\*\*Arguments:\*\*\n\n((?:- .*\n(?:(?: {2,}.*)?\n)*)+)", re.M)
_BULLET = re.compile(r"^- ((?:`\*{0,2}\w+`(?:, | and )?)+): ?", re.M)


def _args_section(block: str, params: set[str]) -> str | None:
    """The bullets of an `**Arguments:**` block as a Google "Args:" section, or None
    when a bullet is not of the form "- `name`[, `name`]: text" with known names."""
    starts = list(_BULLET.finditer(block))
    if not starts or len(starts) != len(re.findall(r"^- ", block, re.M)):
        return None  # a bullet of another form: leave them all as written
    lines = ["Args:"]
    for k, m in enumerate(starts):
        end = starts[k + 1].start() if k + 1 < len(starts) else len(block)
        text = " ".join(block[m.end() : end].split())
        names = re.findall(r"`(\*{0,2}\w+)`", m.group(1))
        if not set(names) <= params:
            return None
        lines.append(f"    {names[0]}: {text}")
        lines += [f"    {name}: see `{names[0]}`." for name in names[1:]]
    return "\n".join(lines) + "\n"


def _tabled(obj) -> None:
    """`obj`'s `**Arguments:**` bullets as an "Args:" section, where they parse."""
    doc = obj.docstring
    if doc is None or "**Arguments:**" not in doc.value:
        return
    stars = {"variadic positional": "*", "variadic keyword": "**"}
    params = {stars.get(p.kind.value, "") + p.name for p in obj.parameters}
    match = _BLOCK.search(doc.value + "\n")
    section = match and _args_section(match.group(1), params)
    if section:
        doc.value = doc.value[: match.start()] + section + doc.value[match.end() :]


class ShowDefaults(griffe.Extension):
    def on_function_instance(self, *, func: griffe.Function, **kwargs) -> None:
        for param in func.parameters:
            text = str(param.default) if param.default is not None else ""
            name = text.removeprefix("defaults.")
            if text.startswith("defaults.") and name in _VALUES:
                param.default = repr(_VALUES[name])
        _tabled(func)

    def on_class_members(self, *, cls: griffe.Class, **kwargs) -> None:
        # A class's arguments are its constructor's, documented on the class.
        try:
            _tabled(cls)
        except (AttributeError, ValueError):
            pass  # no constructor griffe can read: the bullets stay as written
