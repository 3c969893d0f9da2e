"""ament_python package jaw_lab: jaw_sim, jaw_inverse and jaw_tasks."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'jaw_lab'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['jaw_sim', 'jaw_sim.*', 'jaw_inverse', 'jaw_inverse.*',
                                    'jaw_tasks', 'jaw_tasks.*']),
    package_data={'jaw_sim': ['data/*.json', 'data/*.md', 'data/*.txt', 'data/LICENSE',
                              'data/NOTICE', 'data/meshes/*.obj']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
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
        ],
    },
)
