"""WordNet 3.0 for nltk, from Debian's ``wordnet-base`` and ``wordnet-sense-index`` packages.

nltk reads WordNet from ``<dir>/corpora/wordnet/`` for a ``<dir>`` it searches (its
``nltk.data.path``, or the one folder :func:`load` names).
:func:`prepare` copies Debian's files (``/usr/share/wordnet``) there and writes the
``lexnames`` table that Debian does not ship; :func:`load` prepares on first use and returns
nltk's reader. ``python -m step_plugins.planning.wordnet_data`` prepares the default folder
(``scripts/setup.sh`` runs it).
"""

from __future__ import annotations

import os
import shutil
import sys
import warnings
from pathlib import Path
from typing import Any

from step_framework.errors import UserError

#: Where Debian's packages install WordNet.
DEBIAN_WORDNET = Path("/usr/share/wordnet")
#: The Debian packages that hold it.
APT_PACKAGES = ("wordnet-base", "wordnet-sense-index")
#: The files nltk's reader opens (``index.sense`` comes from ``wordnet-sense-index``).
FILES = tuple(f"{kind}.{pos}" for kind in ("data", "index") for pos in ("noun", "verb", "adj", "adv")) + (
    "noun.exc", "verb.exc", "adj.exc", "adv.exc", "index.sense", "cntlist.rev",
)
#: WordNet's fixed lexicographer files (``man 5 lexnames``): name and part of speech (1 noun,
#: 2 verb, 3 adjective, 4 adverb), numbered from 0 in this order.
LEXNAMES: tuple[tuple[str, int], ...] = (
    ("adj.all", 3), ("adj.pert", 3), ("adv.all", 4), ("noun.Tops", 1), ("noun.act", 1), ("noun.animal", 1),
    ("noun.artifact", 1), ("noun.attribute", 1), ("noun.body", 1), ("noun.cognition", 1),
    ("noun.communication", 1), ("noun.event", 1), ("noun.feeling", 1), ("noun.food", 1), ("noun.group", 1),
    ("noun.location", 1), ("noun.motive", 1), ("noun.object", 1), ("noun.person", 1), ("noun.phenomenon", 1),
    ("noun.plant", 1), ("noun.possession", 1), ("noun.process", 1), ("noun.quantity", 1), ("noun.relation", 1),
    ("noun.shape", 1), ("noun.state", 1), ("noun.substance", 1), ("noun.time", 1), ("verb.body", 2),
    ("verb.change", 2), ("verb.cognition", 2), ("verb.communication", 2), ("verb.competition", 2),
    ("verb.consumption", 2), ("verb.contact", 2), ("verb.creation", 2), ("verb.emotion", 2), ("verb.motion", 2),
    ("verb.perception", 2), ("verb.possession", 2), ("verb.social", 2), ("verb.stative", 2), ("verb.weather", 2),
    ("adj.ppl", 3),
)


def default_dir() -> Path:
    """The nltk data folder inside the running environment (``<sys.prefix>/share/nltk_data``,
    a folder nltk searches by default)."""
    return Path(sys.prefix) / "share" / "nltk_data"


def prepare(data_dir: Path, source: Path = DEBIAN_WORDNET) -> Path:
    """Copy WordNet from ``source`` into ``data_dir/corpora/wordnet`` (idempotent); the corpus folder.

    Raises:
        UserError: ``source`` lacks a file nltk needs (the apt packages are not installed), or
            ``data_dir`` cannot be written.
    """
    target = data_dir / "corpora" / "wordnet"
    missing = [name for name in FILES if not (source / name).is_file()]
    if missing:
        if all((target / name).is_file() for name in FILES):
            return target
        raise UserError(f"WordNet is not installed: {source} lacks {', '.join(missing)}",
                        hint=f"apt-get install {' '.join(APT_PACKAGES)} (scripts/setup.sh does it)")
    try:
        target.mkdir(parents=True, exist_ok=True)
        for name in FILES:
            if not (target / name).is_file() or (target / name).stat().st_size != (source / name).stat().st_size:
                tmp = target / f".{name}.{os.getpid()}.tmp"
                shutil.copyfile(source / name, tmp)
                tmp.replace(target / name)
        lexnames = "".join(f"{i:02d}\t{name}\t{pos}\n" for i, (name, pos) in enumerate(LEXNAMES))
        if not (target / "lexnames").is_file() or (target / "lexnames").read_text() != lexnames:
            (target / "lexnames").write_text(lexnames)
    except OSError as error:
        raise UserError(f"cannot prepare WordNet for nltk in {target}: {error}",
                        hint="point the stage's data_dir at a folder you can write, or run scripts/setup.sh") from error
    return target


_READERS: dict[Path, Any] = {}


def load(data_dir: Path | None = None, source: Path = DEBIAN_WORDNET) -> Any:
    """nltk's WordNet reader over ``data_dir`` (default :func:`default_dir`), prepared on first use."""
    data_dir = (data_dir or default_dir()).resolve()
    if data_dir not in _READERS:
        try:
            import nltk
            from nltk.corpus.reader.wordnet import WordNetCorpusReader
        except ImportError as error:
            raise UserError("the wordnet decomposer needs nltk", hint="pip install nltk") from error
        prepare(data_dir, source)
        if str(data_dir) not in nltk.data.path:  # nltk reads only below the folders it searches
            nltk.data.path.insert(0, str(data_dir))
        root = nltk.data.find("corpora/wordnet", paths=[str(data_dir)])  # this folder, not nltk's others
        with warnings.catch_warnings():  # English only: no multilingual reader is wanted
            warnings.filterwarnings("ignore", message="The multilingual functions")
            _READERS[data_dir] = WordNetCorpusReader(root, None)
    return _READERS[data_dir]


if __name__ == "__main__":
    print(f"WordNet for nltk in {prepare(Path(sys.argv[1]) if len(sys.argv) > 1 else default_dir())}")
