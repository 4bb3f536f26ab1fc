"""ament_python package; also installs with `pip install -e`."""
from setuptools import find_packages, setup

PACKAGE = 'mtrnn_lang'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*.yaml', 'data/*.pt', 'config/*.yaml', 'learning/*.cpp']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', ['mtrnn_lang/config/graph.yaml']),
        (f'share/{PACKAGE}/launch', ['launch/graph.launch.py']),
    ],
    install_requires=['setuptools', 'numpy', 'PyYAML', 'rosbags', 'mcap', 'tqdm', 'matplotlib', 'som_codec',
                      'icub_sim_bridge', 'pocketsphinx'],
    zip_safe=True,
    maintainer='mtrnn-lang maintainers',
    maintainer_email='maintainers@mtrnn-lang.invalid',
    description='Verb-noun parser, MTRNN, training, controller and CLI.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mtrnn-lang = mtrnn_lang.cli:main',
            'command_parser = mtrnn_lang.nodes.parser_node:main',
            'recorder = mtrnn_lang.nodes.recorder_node:main',
            'mtrnn_controller = mtrnn_lang.nodes.controller_node:main',
            'speech = mtrnn_lang.nodes.speech_node:main',
        ],
        # One CLI verb per module (ros2cli style); other packages add their own.
        'mtrnn_lang.commands': [
            'send = mtrnn_lang.cli.send',
            'bringup = mtrnn_lang.cli.bringup',
            'bench = mtrnn_lang.cli.bench',
            'demo = mtrnn_lang.cli.demo',
            'record = mtrnn_lang.cli.record',
            'dataset = mtrnn_lang.cli.dataset',
            'som = mtrnn_lang.cli.som',
            'train = mtrnn_lang.cli.train',
            'evaluate = mtrnn_lang.cli.evaluate',
            'listen = mtrnn_lang.cli.listen',
            'paper = mtrnn_lang.cli.paper',
            'docs = mtrnn_lang.cli.docs',
            'levers = mtrnn_lang.cli.levers',
            'teacher = mtrnn_lang.cli.teacher',
            'adapt-speech = mtrnn_lang.cli.adapt_speech',
            'train-listener = mtrnn_lang.cli.train_listener',
        ],
        # Graph nodes that `mtrnn-lang bringup` can start: name = module with main().
        'mtrnn_lang.nodes': [
            'command_parser = mtrnn_lang.nodes.parser_node',
            'recorder = mtrnn_lang.nodes.recorder_node',
            'mtrnn_controller = mtrnn_lang.nodes.controller_node',
            'speech = mtrnn_lang.nodes.speech_node',
        ],
        # Benchmark figures: a callable returning a list of mtrnn_lang.bench.Figure.
        'mtrnn_lang.bench': [
            'parser = mtrnn_lang.bench.graph:parser_figures',
            'record = mtrnn_lang.bench.learning:record_figures',
            'som = mtrnn_lang.bench.learning:som_figures',
            'mtrnn = mtrnn_lang.bench.learning:mtrnn_figures',
            'speech = mtrnn_lang.bench.speech:speech_figures',
        ],
    },
)
