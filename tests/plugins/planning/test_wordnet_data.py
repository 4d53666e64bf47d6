"""WordNet for nltk from Debian's files: prepared idempotently, a clear error when missing."""

from __future__ import annotations

from pathlib import Path

import pytest
from step_plugins.planning import wordnet_data

from step_framework.errors import UserError


def test_missing_debian_files_name_the_apt_packages(tmp_path):
    with pytest.raises(UserError) as error:
        wordnet_data.prepare(tmp_path / "nltk", source=tmp_path / "no-wordnet")
    assert "wordnet-base" in str(error.value.hint) and "wordnet-sense-index" in str(error.value.hint)


@pytest.mark.skipif(not (wordnet_data.DEBIAN_WORDNET / "index.sense").is_file(),
                    reason="apt-get install wordnet-base wordnet-sense-index")
def test_prepare_copies_the_files_and_writes_lexnames(tmp_path):
    pytest.importorskip("nltk")
    corpus = wordnet_data.prepare(tmp_path)
    assert corpus == tmp_path / "corpora" / "wordnet"
    lexnames = (corpus / "lexnames").read_text().splitlines()
    assert len(lexnames) == 45 and lexnames[6] == "06\tnoun.artifact\t1" and lexnames[44] == "44\tadj.ppl\t3"
    before = {p.name: p.stat().st_mtime_ns for p in corpus.iterdir()}
    assert wordnet_data.prepare(tmp_path) == corpus  # a second call copies nothing
    assert {p.name: p.stat().st_mtime_ns for p in corpus.iterdir()} == before
    reader = wordnet_data.load(tmp_path)
    assert "lounge" in reader.synsets("sofa", "n")[0].lemma_names()
    assert reader.synsets("sofa", "n")[0].lexname() == "noun.artifact"  # read through the lexnames table
    assert wordnet_data.load(tmp_path) is reader


@pytest.mark.skipif(not (wordnet_data.DEBIAN_WORDNET / "index.sense").is_file(),
                    reason="apt-get install wordnet-base wordnet-sense-index")
def test_a_folder_it_cannot_write_is_a_user_error(tmp_path):
    (tmp_path / "a-file").write_text("")
    with pytest.raises(UserError) as error:
        wordnet_data.prepare(tmp_path / "a-file" / "nltk")
    assert "data_dir" in str(error.value.hint)


def test_a_prepared_folder_serves_without_the_debian_files(tmp_path):
    corpus = tmp_path / "corpora" / "wordnet"
    corpus.mkdir(parents=True)
    for name in wordnet_data.FILES:
        (corpus / name).write_text("")
    assert wordnet_data.prepare(tmp_path, source=tmp_path / "gone") == corpus


def test_default_dir_is_inside_the_running_environment():
    import sys

    assert wordnet_data.default_dir() == Path(sys.prefix) / "share" / "nltk_data"
