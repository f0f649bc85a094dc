"""No test writes into the working tree: every output goes to a tmp_path.

conftest.py's autouse fixture fails a test that leaves a file or folder in the repository's
top level or in its runs/ (a recorder started with its default output writes
runs/<date-time>/bag under the current folder, which is the repository under ``make test``).
"""

import os
import shutil
import uuid

from conftest import nothing_left_in_the_tree, REPO
import pytest


def test_a_test_that_leaves_a_run_folder_in_the_tree_is_failed_naming_it():
    runs = os.path.join(REPO, 'runs')
    had_runs = os.path.isdir(runs)
    name = f'left-by-a-test-{uuid.uuid4().hex[:8]}'
    try:
        with pytest.raises(AssertionError,
                           match=rf'the test left (runs, )?runs/{name} in the working tree'):
            with nothing_left_in_the_tree():
                os.makedirs(os.path.join(runs, name, 'bag'))
    finally:
        shutil.rmtree(os.path.join(runs, name), ignore_errors=True)
        if not had_runs:
            shutil.rmtree(runs, ignore_errors=True)
