"""The README and docs/ stay true to the repository: the README's two first
commands (the second is the test command ``.ci/run`` runs), relative links that
lead to files, and a README short enough to be read."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CI_RUN = ROOT / ".ci" / "run"
MAX_README_LINES = 160

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def first_bash_block(text: str) -> list[str]:
    """The lines of the first ```bash block."""
    lines = text.splitlines()
    start = lines.index("```bash") + 1
    end = lines.index("```", start)
    return lines[start:end]


def ci_test_command() -> str:
    """The line of .ci/run that runs pytest (there must be exactly one)."""
    commands = [line.strip() for line in CI_RUN.read_text(encoding="utf-8").splitlines()
                if "pytest" in line and not line.strip().startswith("#")]
    assert len(commands) == 1, f".ci/run should run pytest on one line, found {commands}"
    return commands[0]


def relative_links(text: str) -> list[str]:
    """Targets of the Markdown links and images outside code, less URLs and in-page anchors."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.MULTILINE | re.DOTALL)  # fenced blocks
    text = re.sub(r"`[^`\n]*`", "", text)  # code spans
    targets = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"):
            continue  # http:, https:, mailto: ... and anchors in the same page
        targets.append(target.split("#", 1)[0])
    return targets


def test_readme_first_bash_block_has_exactly_two_commands():
    block = first_bash_block(README.read_text(encoding="utf-8"))
    assert len(block) == 2, block
    assert all(line.strip() for line in block), block


def test_readme_second_command_is_the_test_command_ci_runs():
    block = first_bash_block(README.read_text(encoding="utf-8"))
    assert block[1].strip() == ci_test_command()


def test_every_relative_link_points_to_a_file_that_exists():
    pages = [README, *sorted((ROOT / "docs").glob("*.md"))]
    assert len(pages) > 1, "docs/ has no pages"
    broken = []
    for page in pages:
        for target in relative_links(page.read_text(encoding="utf-8")):
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, "links to missing files:\n" + "\n".join(broken)


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES}): move detail to docs/"


def test_link_finder_sees_links_and_images_but_not_code():
    text = ("see [cli](docs/cli.md#exit) and ![shot](a/b.png \"title\"), [web](https://x.org), [here](#top)\n"
            "`[not](code.md)`\n```\n[nor](block.md)\n```\n")
    assert relative_links(text) == ["docs/cli.md", "a/b.png"]
