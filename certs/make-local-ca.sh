#!/bin/sh
# Makes a local CA and a server certificate for telerobotd with the openssl CLI, the same
# shape telerobotd makes by itself on first start (EC P-256; SAN localhost, 127.0.0.1, ::1
# and any extra names given). Private keys are written 0600 and must never be committed.
#   certs/make-local-ca.sh DIR [EXTRA_SAN ...]     e.g. certs/make-local-ca.sh data/tls IP:192.0.2.10
set -eu
dir=${1:?usage: make-local-ca.sh DIR [EXTRA_SAN ...]}
shift
mkdir -p "$dir"
umask 077
san="DNS:localhost,IP:127.0.0.1,IP:::1"
for extra in "$@"; do san="$san,$extra"; done
if [ ! -f "$dir/ca.key" ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 3650 \
    -subj "/O=Telerobot/CN=Telerobot local CA" -keyout "$dir/ca.key" -out "$dir/ca.crt" \
    -addext "basicConstraints=critical,CA:TRUE,pathlen:0" -addext "keyUsage=critical,keyCertSign,cRLSign"
fi
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj "/O=Telerobot/CN=localhost" \
  -keyout "$dir/server.key" -out "$dir/server.csr"
ext=$(mktemp)
printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth\nsubjectAltName=%s\n' "$san" > "$ext"
openssl x509 -req -in "$dir/server.csr" -CA "$dir/ca.crt" -CAkey "$dir/ca.key" -CAcreateserial -days 825 \
  -sha256 -extfile "$ext" -out "$dir/server.crt"
rm -f "$ext" "$dir/server.csr"
chmod 644 "$dir/ca.crt" "$dir/server.crt"
echo "CA:          $dir/ca.crt   (give this to curl --cacert, telerobotctl --ca / TELEROBOT_CA, or your browser)"
echo "certificate: $dir/server.crt"
echo "key:         $dir/server.key  (telerobotd --cert $dir/server.crt --key $dir/server.key)"
