"""mkdocs hooks (``make docs``): the repository's README as the site's "Getting started" page.

The docs link to ``../README.md`` (right on a git host, where docs/ sits beside it); on the site that page is
``getting-started.md``, made from the README with its ``docs/`` links pointing at the pages beside it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PAGE = "getting-started.md"


def on_files(files: Any, config: Any) -> Any:
    from mkdocs.structure.files import File

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    files.append(File.generated(config, PAGE, content=re.sub(r"\]\(docs/", "](", text)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    return markdown.replace("](../README.md", f"]({PAGE}")
