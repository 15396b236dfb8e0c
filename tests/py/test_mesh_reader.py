"""The isolated mesh reader in the installed package: grasp_tool_mesh_reader sits next to
_core, and Python's file loads go through it (docs/cpp.md)."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import grasp_tool
from conftest import YCB


def test_reader_is_installed_next_to_the_module():
    reader = Path(grasp_tool._core.mesh_reader_path())
    assert reader.name == "grasp_tool_mesh_reader"
    assert reader.parent == Path(grasp_tool._core.__file__).parent
    assert os.access(reader, os.X_OK)


def test_file_loads_go_through_the_reader(tmp_path):
    # A reader that dies of SIGSEGV, chosen by the environment variable: the load fails with
    # the crash message, so the OBJ was not read in-process.
    fake = tmp_path / "crashing_reader"
    fake.write_text("#!/bin/sh\nkill -SEGV $$\n")
    fake.chmod(0o755)
    code = textwrap.dedent(f"""
        import json, grasp_tool
        try:
            grasp_tool.load_object({str(YCB / "044_flat_screwdriver.obj")!r}, samples=0)
        except grasp_tool.MeshError as e:
            print(json.dumps(str(e)))
        else:
            print(json.dumps(None))
    """)
    env = dict(os.environ, GRASP_TOOL_MESH_READER=str(fake))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    message = json.loads(run.stdout.strip().splitlines()[-1])
    assert message is not None and "the mesh reader (assimp) crashed on this file (signal 11" in message
