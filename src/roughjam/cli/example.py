"""``roughjam example [NAME]``: the example sweep files shipped with the package.

    roughjam example              # list them: name and first comment line
    roughjam example quick        # print examples/quick.toml to standard output

The files are package data (``roughjam/examples/*.toml``, in the repository a link to
``examples/``), so an installed wheel has them: ``roughjam example quick > quick.toml``
then ``roughjam sweep quick.toml``.  An unknown name is a one-line error (exit status 2).
"""
from __future__ import annotations

from importlib.resources import files

from .usage import UsageError, emit, examples


def example_files() -> dict:
    """name -> resource (``importlib.resources`` Traversable) of every examples/*.toml."""
    folder = files("roughjam") / "examples"
    found = [f for f in folder.iterdir() if f.name.endswith(".toml")] if folder.is_dir() else []
    return dict(sorted((f.name[:-len(".toml")], f) for f in found))


def example_text(name: str) -> str:
    """The text of the example called ``name`` (with or without .toml); UsageError if none."""
    table = example_files()
    key = name[:-len(".toml")] if name.endswith(".toml") else name
    if key not in table:
        raise UsageError(f"example must be one of {', '.join(table) or 'none'} (got {name!r})")
    return table[key].read_text(encoding="utf-8")


def summary(text: str) -> str:
    """The first comment line of a sweep file, without its '#'."""
    for line in text.splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
    return ""


def add_parser(sub):
    p = sub.add_parser("example", help="list the example sweep files, or print one",
                       description="List the example sweep files shipped with roughjam (name "
                                   "and first comment line),\nor print one to standard output.",
                       epilog=examples("roughjam example                 # the list",
                                       "roughjam example quick > quick.toml",
                                       "roughjam sweep quick.toml"))
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="the example to print (roughjam example NAME > NAME.toml)")
    return p


def run(args) -> int:
    if args.name is None:
        table = example_files()
        width = max(map(len, table), default=0)
        emit("\n".join(f"{name:<{width}}  {summary(f.read_text(encoding='utf-8'))}"
                       for name, f in table.items()))
        return 0
    emit(example_text(args.name).rstrip("\n"))
    return 0
