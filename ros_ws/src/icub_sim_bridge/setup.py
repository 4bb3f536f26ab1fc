"""ament_python package; also installs with `pip install -e`."""
from setuptools import find_packages, setup

PACKAGE = 'icub_sim_bridge'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'pybullet'],
    zip_safe=True,
    maintainer='mtrnn-lang maintainers',
    maintainer_email='maintainers@mtrnn-lang.invalid',
    description='Simulated iCub (pybullet), objects, tracker and ROS 2 bridge.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'icub_sim_bridge = icub_sim_bridge.bridge_node:main',
        ],
        'mtrnn_lang.nodes': [
            'icub_sim_bridge = icub_sim_bridge.bridge_node',
        ],
        'mtrnn_lang.bench': [
            'sim = icub_sim_bridge.benchmarks:sim_figures',
        ],
    },
)
