"""ament_python package jaw_lab: jaw_sim, jaw_inverse and jaw_tasks."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'jaw_lab'

# Compatible ranges (the API the code uses); requirements.txt pins the tested versions, and
# tests/project/test_packaging.py checks each pin lies in its range and each third-party import is declared.
INSTALL_REQUIRES = [
    'setuptools',
    'numpy>=2.2,<3',
    'scipy>=1.14,<2',
    'osqp>=1.0,<2',  # the 1.x solver object (update_data_mat, warm_start)
    'daqp>=0.11,<0.12',
    'numba>=0.61,<1',
    'llvmlite>=0.44,<1',  # numba's code generator; qp/active_set.py declares an intrinsic with it
    'PyYAML>=6,<7',
    'matplotlib>=3.9,<4',
    'mcap>=1.2,<2',
    'zstandard>=0.22,<1',
    'trimesh>=4.5,<6',
    'fast-simplification>=0.1.9,<0.3',
    'ezc3d>=1.5,<2',
    'dask>=2024.8',
    'distributed>=2024.8',
    'pyarrow>=17,<27',
    'pandas>=2.2,<4',
    'tqdm>=4.66,<5',
    'rosbags>=0.10,<0.12',
    'foxglove-sdk>=0.30,<0.31',  # foxglove.layouts and the WebSocket server's API
]
# ROS 2 Jazzy from PyPI wheels (a ROS install provides these instead; package.xml names them).
EXTRAS_REQUIRE = {
    'ros': ['ros-jazzy-rclpy>=7.1,<8', 'ros-jazzy-common-interfaces>=5.3,<6',
            'ros-jazzy-rmw-fastrtps-cpp>=8.4,<9'],
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['jaw_sim', 'jaw_sim.*', 'jaw_inverse', 'jaw_inverse.*',
                                    'jaw_tasks', 'jaw_tasks.*']),
    package_data={'jaw_sim': ['data/*.json', 'data/*.md', 'data/*.txt', 'data/LICENSE',
                              'data/NOTICE', 'data/meshes/*.obj', 'data/reference/*',
                              'data/reference/*/*',
                              'data/reference_artisynth/*', 'data/reference_artisynth/*/*',
                              'data/reference_artisynth/*/*/*', 'data/reference_artisynth/*/*/*/*'],
                  'jaw_tasks.core': ['data/*.yaml'],
                  'jaw_tasks.analysis': ['data/*.js', 'data/three/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS_REQUIRE,
    python_requires='>=3.11',
    zip_safe=False,
    maintainer='jaw_lab developers',
    maintainer_email='jaw_lab@example.org',
    description='Hemimandibulectomy jaw: forward dynamics, inverse tracking QP, ROS 2 graph.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'jaw-lab = jaw_tasks.app.cli:main',
            'simulator = jaw_tasks.ros.nodes.simulator:main',
            'inverse_controller = jaw_tasks.ros.nodes.controller:main',
            'task_streamer = jaw_tasks.ros.nodes.streamer:main',
            'recorder = jaw_tasks.ros.nodes.recorder:main',
            'mocap_source = jaw_tasks.ros.nodes.mocap_source:main',
            'foxglove_view = jaw_tasks.ros.nodes.foxglove_view:main',
        ],
    },
)
