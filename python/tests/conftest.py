"""Fixtures shared by the tests: the embedded demo, the C CLI (VEBS_CLI) and the ICT data (VEBS_ICT_DIR)."""
import os
import subprocess

import pytest

import vebs


@pytest.fixture(scope="session")
def demo():
    """The embedded demo: template neutral, target, template shapes (name -> positions), labels."""
    return {"source_rest": vebs.demo.template(), "target": vebs.demo.target(), "shapes": vebs.demo.shapes(),
            "labels": vebs.demo.labels()}


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("VEBS_CLI")
    if not path:
        pytest.skip("VEBS_CLI is not set (ctest sets it to the built vebs program)")
    return path


def run_cli(cli, *args):
    done = subprocess.run([cli, *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert done.returncode == 0, "vebs %s failed (%d): %s%s" % (args[0], done.returncode, done.stdout, done.stderr)
    return done.stdout


@pytest.fixture(scope="session")
def demo_cli_out(cli, tmp_path_factory):
    """The folder `vebs demo --out` wrote (template/, plain/, ve/, report.json)."""
    out = tmp_path_factory.mktemp("demo")
    run_cli(cli, "demo", "--out", out)
    return out


@pytest.fixture(scope="session")
def ict_dir():
    d = os.environ.get("VEBS_ICT_DIR")
    if not d:
        pytest.skip("no ICT-FaceKit data: VEBS_DATA_DIR was not configured (configure with -DVEBS_DATA_DIR=DIR, "
                    "DIR holding ict-facekit/; ctest then unpacks it and sets VEBS_ICT_DIR)")
    assert os.path.exists(os.path.join(d, "FaceXModel", "generic_neutral_mesh.obj")), \
        "VEBS_ICT_DIR=%s holds no FaceXModel/generic_neutral_mesh.obj" % d
    return d


@pytest.fixture(scope="session")
def ict_parts(ict_dir):
    """ICT-FaceKit's parts.txt (in VEBS_DATA_DIR/ict-facekit, next to the packed data)."""
    data = os.environ.get("VEBS_DATA_DIR")
    if not data:
        pytest.skip("VEBS_DATA_DIR is not set (ctest sets it; parts.txt lives in its ict-facekit folder)")
    path = os.path.join(data, "ict-facekit", "parts.txt")
    assert os.path.exists(path), path
    return path
