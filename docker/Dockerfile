# The same graph on a real ROS 2 Jazzy install (not built in CI here: no Docker engine).
#   docker build -f docker/Dockerfile -t mtrnn-lang .
#   docker run --rm -it mtrnn-lang            # runs the tests
#   docker run --rm -it mtrnn-lang bash -lc 'mtrnn-lang demo "lift the ball"'
FROM ros:jazzy-ros-base

RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-venv python3-dev g++ espeak-ng sox ros-jazzy-diagnostic-msgs ros-jazzy-trajectory-msgs \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY requirements.txt /ws/requirements.txt
# ROS itself comes from the image; the Python dependencies from the project's own pins.
RUN grep -v '^ros-jazzy-\|^colcon' requirements.txt > /tmp/req.txt \
    && pip3 install --break-system-packages --no-cache-dir -r /tmp/req.txt

COPY . /ws
RUN . /opt/ros/jazzy/setup.sh && cd ros_ws && colcon build --symlink-install

ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
RUN printf '. /opt/ros/jazzy/setup.sh\n. /ws/ros_ws/install/setup.sh\n' >> /root/.bashrc
CMD ["bash", "-lc", ". /opt/ros/jazzy/setup.sh && . /ws/ros_ws/install/setup.sh && python3 -m pytest -q /ws"]
