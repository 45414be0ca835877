"""Dataset ids of the export formats, checked before any work: the one rule the format dispatcher
(formats.py) and each format's own module (lerobot.py, minari.py) share."""

from __future__ import annotations

import re

from pear.errors import UsageError

#: a dataset id of each format: Minari's ``(namespace/)name-vN``, LeRobot's (Hugging Face) ``owner/name``
_ID_FORMS = {
    "minari": (re.compile(r"(?:[A-Za-z0-9_][A-Za-z0-9_-]*/)*[A-Za-z0-9_][A-Za-z0-9_-]*-v[0-9]+"),
               "(namespace/)name-vN, e.g. pear/pick/expert-v0: letters, digits, _ and -"),
    "lerobot": (re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*/[A-Za-z0-9_][A-Za-z0-9_.-]*"),
                "owner/name, e.g. pear/pick: letters, digits, _, - and ."),
}


def check_dataset_id(dataset_id: str, fmt: str) -> str:
    """UsageError unless ``dataset_id`` is an id of format ``fmt`` (``minari`` or ``lerobot``)."""
    pattern, form = _ID_FORMS[fmt]
    if not isinstance(dataset_id, str) or not pattern.fullmatch(dataset_id) or len(dataset_id) > 200:
        raise UsageError(f"--id {dataset_id!r} is not a {fmt} dataset id: {form}")
    return dataset_id
