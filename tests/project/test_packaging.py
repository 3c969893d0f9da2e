"""Packaging: declared dependencies match the code and the lock, and the built wheel works on its own.

The wheel test builds ``jaw_lab`` from a copy of this tree (``pip wheel --no-deps``), installs it into a
fresh virtual environment whose third-party packages come from the running venv (a ``.pth`` line: no
network here), and imports every module of the installed wheel there, in isolated mode (``-I``: no
PYTHONPATH, no source tree), checking each comes from the wheel and the data files ship with it.
"""
from __future__ import annotations

import ast
import json
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path
from xml.etree import ElementTree

import pytest
from packaging.requirements import Requirement

from tests.support.paths import REPO_ROOT as ROOT

PACKAGES = ('jaw_sim', 'jaw_inverse', 'jaw_tasks')


# ROS 2 Python packages: a ROS install provides them (package.xml), PyPI wheels via the 'ros' extra.
ROS_MODULES = {'rclpy', 'ament_index_python', 'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs',
               'std_msgs', 'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'diagnostic_msgs', 'visualization_msgs'}


# Import name -> distribution name, where they differ.
DISTRIBUTION = {'yaml': 'PyYAML', 'fast_simplification': 'fast-simplification', 'foxglove': 'foxglove-sdk'}


# Distribution -> rosdep key, where rosdep has one (rosdep/python.yaml); others are pip-only.
ROSDEP = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba', 'PyYAML': 'python3-yaml',
          'matplotlib': 'python3-matplotlib', 'pandas': 'python3-pandas', 'tqdm': 'python3-tqdm',
          'trimesh': 'python3-trimesh-pip', 'rosbags': 'python3-rosbags-pip'}


def _setup_literal(name: str) -> object:
    """A module-level literal of setup.py (read, not executed: running it would call setup())."""
    for node in ast.parse((ROOT / 'setup.py').read_text()).body:
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', None) == name for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f'setup.py has no {name}')


def _install_requires() -> dict[str, Requirement]:
    reqs = [Requirement(r) for r in _setup_literal('INSTALL_REQUIRES')]  # type: ignore[union-attr]
    return {r.name.lower(): r for r in reqs}


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for text in path.read_text().splitlines():
        line = text.split('#')[0].strip()
        if line and not line.startswith('-r'):
            name, version = line.split('==')
            pins[name.lower()] = version
    return pins


def third_party_imports(package_dirs: list[Path]) -> dict[str, set[str]]:
    """Top-level third-party modules imported anywhere in the packages -> the files importing them."""
    found: dict[str, set[str]] = {}
    for directory in package_dirs:
        for path in directory.rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    top = name.split('.')[0]
                    if top not in sys.stdlib_module_names and top not in PACKAGES:
                        found.setdefault(top, set()).add(str(path.relative_to(directory.parent)))
    return found


_CHECK = r"""
import importlib, importlib.metadata as md, json, sys
from pathlib import Path
site = Path(sys.argv[1])
dist = md.distribution('jaw_lab')
files = [f for f in dist.files if f.suffix == '.py' and f.parts[0] in ('jaw_sim', 'jaw_inverse', 'jaw_tasks')]
modules = sorted('.'.join(f.with_suffix('').parts).removesuffix('.__init__') for f in files)
foreign = {}
for name in modules:
    module = importlib.import_module(name)
    if not Path(module.__file__).resolve().is_relative_to(site.resolve()):
        foreign[name] = module.__file__
import jaw_sim.model, jaw_sim.meshes
model = jaw_sim.model.build_model()
mesh = jaw_sim.meshes.load_model_mesh('postcan')
share = Path(sys.prefix) / 'share' / 'jaw_lab'
print(json.dumps({'dist': str(dist.locate_file('')), 'modules': modules, 'foreign': foreign,
                  'requires': md.requires('jaw_lab'), 'activation_names': list(model.activation_names),
                  'postcan_vertices': mesh.n_vertices,
                  'data': sorted(str(f) for f in dist.files if 'data' in f.parts),
                  'share': sorted(str(p.relative_to(share)) for p in share.rglob('*') if p.is_file())}))
"""


def test_every_pin_lies_in_its_declared_range() -> None:
    declared = _install_requires()
    runtime = _pins(ROOT / 'requirements.txt')
    ros = {Requirement(r).name: Requirement(r) for r in _setup_literal('EXTRAS_REQUIRE')['ros']}  # type: ignore[index]
    for name, version in runtime.items():
        requirement = declared.get(name) or ros.get(name)
        assert requirement is not None, f'requirements.txt pins {name} but setup.py does not declare it'
        assert requirement.specifier.contains(version), f'{name}=={version} is outside {requirement}'
        assert requirement.specifier, f'{name}: give a compatible range'
    assert set(declared) - {'setuptools'} <= set(runtime), 'a declared dependency has no pin'


def test_every_third_party_import_is_declared_in_setup_and_package_xml() -> None:
    imports = third_party_imports([ROOT / p for p in PACKAGES])
    assert {'numpy', 'daqp', 'osqp', 'mcap', 'trimesh', 'rclpy'} <= set(imports)  # the scan sees imports
    declared = _install_requires()
    xml = (ROOT / 'package.xml').read_text()
    exec_depends = {e.text for e in ElementTree.fromstring(xml).iter('exec_depend')}  # noqa: S314 - our file
    pip_only = set(re.search(r'pip-only: ([^\n]*?) -->', xml).group(1).split())  # type: ignore[union-attr]
    for module, files in sorted(imports.items()):
        if module in ROS_MODULES:
            assert module in exec_depends, f'package.xml lacks exec_depend {module} (imported by {sorted(files)})'
            continue
        distribution = DISTRIBUTION.get(module, module)
        assert distribution.lower() in declared, f'setup.py lacks {distribution} (imported by {sorted(files)})'
        key = ROSDEP.get(distribution)
        if key is None:
            assert distribution in pip_only, f'package.xml names neither a rosdep key nor pip-only {distribution}'
        else:
            assert key in exec_depends, f'package.xml lacks exec_depend {key}'
    for name in declared:  # every declared dependency also appears in package.xml
        if name != 'setuptools':
            distribution = next(d for d in (*ROSDEP, *pip_only) if d.lower() == name)
            assert ROSDEP.get(distribution) in exec_depends or distribution in pip_only


@pytest.mark.slow
def test_built_wheel_installs_and_imports_every_module_on_its_own(tmp_path: Path) -> None:
    source = tmp_path / 'src'
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '*.nbi', '*.nbc')
    for name in (*PACKAGES, 'config', 'resource'):
        shutil.copytree(ROOT / name, source / name, ignore=ignore)
    for name in ('setup.py', 'setup.cfg', 'package.xml'):
        shutil.copy2(ROOT / name, source / name)
    run = dict(capture_output=True, text=True, timeout=600)
    built = subprocess.run([sys.executable, '-m', 'pip', 'wheel', '--no-deps', '--no-build-isolation',
                            '--disable-pip-version-check', '-w', str(tmp_path / 'dist'), str(source)], **run)
    assert built.returncode == 0, built.stdout + built.stderr
    wheel, = (tmp_path / 'dist').glob('jaw_lab-*.whl')
    venv = tmp_path / 'venv'
    subprocess.run([sys.executable, '-m', 'venv', '--without-pip', str(venv)], check=True, **run)
    python = venv / 'bin' / 'python'
    installed = subprocess.run([sys.executable, '-m', 'pip', '--python', str(python), 'install', '--no-deps',
                                '--no-index', '--disable-pip-version-check', str(wheel)], **run)
    assert installed.returncode == 0, installed.stdout + installed.stderr
    site = Path(subprocess.run([str(python), '-c', 'import sysconfig; print(sysconfig.get_path("purelib"))'],
                               check=True, **run).stdout.strip())
    (site / 'shared_venv.pth').write_text(sysconfig.get_path('purelib') + '\n')  # third-party packages only
    (tmp_path / 'check.py').write_text(_CHECK)
    checked = subprocess.run([str(python), '-I', str(tmp_path / 'check.py'), str(site)], cwd=tmp_path, **run)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    report = json.loads(checked.stdout.strip().splitlines()[-1])

    assert Path(report['dist']).resolve() == site.resolve()  # the wheel's metadata, not the editable install
    assert report['foreign'] == {}, 'modules imported from outside the wheel'
    in_tree = sorted('.'.join(p.relative_to(ROOT).with_suffix('').parts).removesuffix('.__init__')
                     for package in PACKAGES for p in (ROOT / package).rglob('*.py'))
    assert report['modules'] == in_tree  # every module of the tree is in the wheel and imported
    from jaw_sim.meshes import load_model_mesh
    from jaw_sim.model import build_model
    assert report['activation_names'] == list(build_model().activation_names)  # model.json read
    assert report['postcan_vertices'] == load_model_mesh('postcan').n_vertices == 14855  # meshes read
    for data in ('model.json', 'postures.json', 'LICENSE', 'NOTICE', 'meshes/postcan.obj', 'meshes/maxilla.obj'):
        assert f'jaw_sim/data/{data}' in report['data'], data
    reruns = ROOT / 'jaw_sim' / 'data' / 'reference_artisynth'  # ArtiSynth's reruns with forces, every file
    assert {f'jaw_sim/data/reference_artisynth/{p.relative_to(reruns).as_posix()}' for p in reruns.rglob('*')
            if p.is_file()} <= set(report['data'])
    configs = sorted(p.name for p in (ROOT / 'config').glob('*.yaml'))
    assert report['share'] == sorted(['package.xml', *(f'config/{c}' for c in configs)])
    declared = {Requirement(r).name for r in report['requires'] if 'extra ==' not in r}
    for module in third_party_imports([site / p for p in PACKAGES]):
        if module not in ROS_MODULES:
            assert DISTRIBUTION.get(module, module) in declared, module
