#!/usr/bin/env bash
# A local broker for the fleet page, from the repository root:
#   deploy/mosquitto/run-local.sh          # mosquitto on 127.0.0.1:1883 (MQTT) and :9001 (wss)
# Then, for each robot (its id is its user name, as in deploy/mosquitto/telerobot.acl):
#   TELEROBOT_MQTT_USERNAME=arm1 TELEROBOT_MQTT_PASSWORD=arm1-secret \
#     build/bin/telerobotd --mqtt mqtt://127.0.0.1:1883 --robot-id arm1
# and open https://127.0.0.1:8443/fleet.html?broker=wss://127.0.0.1:9001/ .
# The wss listener uses a copy of telerobotd's local certificate (data/tls, made at its first start).
# Passwords: TELEROBOT_MQTT_PASSWORDS="arm1:secret1 arm2:secret2 observer:secret3", else
# <user>-secret (fine on one machine's loopback, not beyond it).
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ ! -f data/tls/server.crt ]; then
  echo "no data/tls/server.crt yet: start telerobotd once (scripts/setup.sh run) to make it" >&2
  exit 1
fi
mkdir -p data/mosquitto
umask 077
: > data/mosquitto/passwd
for pair in ${TELEROBOT_MQTT_PASSWORDS:-arm1:arm1-secret arm2:arm2-secret observer:observer-secret}; do
  mosquitto_passwd -b data/mosquitto/passwd "${pair%%:*}" "${pair#*:}"
done
cp data/tls/server.crt data/tls/server.key data/mosquitto/
# As root, mosquitto switches to the `mosquitto` user, which must be able to read what it needs.
if [ "$(id -u)" = 0 ]; then chown -R mosquitto: data/mosquitto; fi
exec mosquitto -c deploy/mosquitto/mosquitto.conf
