"""ament_python packaging of kroco_ros (installed by `make setup` with `pip install -e .`)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'kroco_ros'

setup(
    name=package_name,
    version='0.2.0',
    package_dir={'': 'src'},
    packages=find_packages('src'),
    include_package_data=True,
    package_data={package_name: ['data/*', 'config/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/profiles', glob('config/profiles/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='kroco_ros developers',
    maintainer_email='maintainers@kroco-ros.example.org',
    description='Online recognition of force-based robot skills during kinesthetic teaching.',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': [
            'kroco = kroco_ros.cli:main',
            'kroco-driver = kroco_ros.nodes.driver:main',
            'kroco-segmenter = kroco_ros.nodes.segmenter:main',
            'kroco-classifier = kroco_ros.nodes.classifier:main',
            'kroco-policy = kroco_ros.nodes.policy:main',
            'kroco-conditioner = kroco_ros.nodes.conditioner:main',
            'kroco-teleop = kroco_ros.nodes.teleop:main',
            'kroco-foxglove = kroco_ros.nodes.foxglove_bridge:main',
            'kroco-executor = kroco_ros.nodes.executor:main',
        ],
    },
)
