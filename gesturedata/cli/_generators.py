"""``gesturedata generators``: list the registered gesture generators and their status."""

from __future__ import annotations

import click

from gesturedata.cli._common import emit_json, json_option


@click.command("generators")
@json_option
def command(as_json: bool) -> None:
    """List installed gesture generators: name, package, version, and whether they can run
    (with the command that installs what is missing)."""
    from gesturedata.generators.registry import available_generators

    infos = available_generators()
    if as_json:
        emit_json({"generators": [i.as_dict() for i in infos]})
        return
    rows = [("name", "package", "version", "status")]
    for info in infos:
        if info.available:
            status = "available"
        else:
            status = f"unavailable: {info.error}"
            if info.install_hint:
                status += f" (install: {info.install_hint})"
        rows.append((info.name, info.package or "?", info.version or "?", status))
    widths = [max(len(r[c]) for r in rows) for c in range(3)]
    for row in rows:
        click.echo(
            "  ".join(cell.ljust(w) for cell, w in zip(row[:3], widths, strict=True))
            + "  "
            + row[3]
        )
