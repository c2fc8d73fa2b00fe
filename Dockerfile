# WebEyeTrack server: the web app, its npm-served assets, the shipped model and the study API.
#   docker build -t webeyetrack . && docker run -p 8000:8000 -v webeyetrack-data:/data webeyetrack
# Same install path as a developer machine (scripts/install.sh), so the image and a clone agree.
FROM python:3.11-slim-bookworm

RUN apt-get update \
 && apt-get install -y --no-install-recommends nodejs npm libgl1 libglib2.0-0 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY . /app
RUN PYTHON=python3.11 bash scripts/install.sh && rm -rf /root/.cache /root/.npm

ENV WEBEYETRACK_DATA_DIR=/data
VOLUME ["/data"]
EXPOSE 8000
CMD [".venv/bin/webeyetrack", "serve", "--host", "0.0.0.0", "--port", "8000"]
