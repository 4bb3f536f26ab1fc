"""ament_python package; also installs with `pip install -e`."""
from setuptools import find_packages, setup

PACKAGE = 'som_codec'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'icub_sim_bridge'],
    zip_safe=True,
    maintainer='mtrnn-lang maintainers',
    maintainer_email='maintainers@mtrnn-lang.invalid',
    description='SOM codecs: sparse codes for language, vision and motor values.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'som_encoder = som_codec.encoder_node:main',
            'som_decoder = som_codec.decoder_node:main',
        ],
        'mtrnn_lang.nodes': [
            'som_encoder = som_codec.encoder_node',
            'som_decoder = som_codec.decoder_node',
        ],
    },
)
