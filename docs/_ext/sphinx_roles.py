"""A Griffe extension for the documentation site: the docstrings' Sphinx roles
(``:func:`~seds_casadi.x.f```, ``:class:`Demos```) become cross-references to the API pages
where their target is documented there, and inline code otherwise (a module or constant the
reference does not show), so that no role is rendered as raw text and no link is broken."""

from __future__ import annotations

import re
from pathlib import Path

import griffe

ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|attr|data|exc|obj|const):`(~?)([\w.]+)(\(\))?`")
API_PAGES = Path(__file__).resolve().parents[1] / "api"
ROOT = API_PAGES.parents[1]
DIRECTIVE = re.compile(r"^::: *([\w.]+)", re.M)


def documented() -> set[str]:
    """The identifiers the API pages render (``::: ident`` lines)."""
    return {m.group(1) for page in API_PAGES.glob("*.md") for m in DIRECTIVE.finditer(page.read_text())}


class SphinxRoles(griffe.Extension):
    """Rewrite the roles of every docstring before it is parsed."""

    def __init__(self) -> None:
        super().__init__()
        self.targets = documented()

    def _linkable(self, target: str) -> bool:
        """A rendered object, or a public member of a rendered class or module."""
        parent, _, name = target.rpartition(".")
        if target in self.targets:
            return True
        if parent not in self.targets or name.startswith("_"):
            return False
        is_module = (ROOT / parent.replace(".", "/")).with_suffix(".py").is_file()
        return is_module or parent.rsplit(".", 1)[-1][:1].isupper()

    def _resolve(self, target: str, obj: griffe.Object) -> str | None:
        """The full path of ``target`` seen from ``obj`` (itself, its parents, its module), if linkable."""
        scopes = [target]
        scope = obj if obj.is_class else obj.parent  # Sphinx looks in the class, then outwards
        while scope is not None:
            scopes.append(f"{scope.path}.{target}")
            scope = scope.parent
        return next((s for s in scopes if self._linkable(s)), None)

    def _rewrite(self, text: str, obj: griffe.Object) -> str:
        def replace(match: re.Match) -> str:
            short, target, call = match.group(1), match.group(2), match.group(3) or ""
            shown = (target.rsplit(".", 1)[-1] if short else target) + call
            path = self._resolve(target, obj)
            return f"[`{shown}`][{path}]" if path else f"`{shown}`"

        return ROLE.sub(replace, text)

    def on_instance(self, *, node, obj: griffe.Object, agent, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = self._rewrite(obj.docstring.value, obj)
