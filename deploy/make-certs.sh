#!/usr/bin/env bash
# Certificates for a yana run over several hosts, mutual TLS (launcher --tls DIR):
#
#   deploy/make-certs.sh OUT HOST [HOST...]
#
# makes a certificate authority for the run in OUT/ca/ (ca.pem, and ca.key, which stays with
# whoever makes certificates: never copy it to a host), and for each HOST a directory
# OUT/HOST/ with ca.pem, host.pem and host.key (ECDSA P-256, valid 825 days), to copy to that
# host and give to the launcher there as --tls OUT/HOST. A host whose certificate this CA did
# not sign is refused. Running it again with an existing OUT reuses its CA and adds hosts
# (an existing host's certificate is made anew).
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 OUT HOST [HOST...]  (e.g. $0 certs learner-host actor-host-1)" >&2
  exit 2
fi
command -v openssl >/dev/null || { echo "make-certs: openssl not found (deploy/setup.sh installs it)" >&2; exit 1; }
out=$1
shift
umask 077
mkdir -p "$out/ca"
if [ ! -f "$out/ca/ca.key" ]; then
  openssl ecparam -name prime256v1 -genkey -noout -out "$out/ca/ca.key"
  openssl req -x509 -new -key "$out/ca/ca.key" -sha256 -days 825 -subj "/CN=yana run CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$out/ca/ca.pem" 2>/dev/null
fi
for host in "$@"; do
  case "$host" in
    ""|*[!A-Za-z0-9._-]*) echo "make-certs: host name '$host': letters, digits, '.', '_' and '-' only" >&2; exit 2 ;;
  esac
  d="$out/$host"
  mkdir -p "$d"
  openssl ecparam -name prime256v1 -genkey -noout -out "$d/host.key.sec1"
  # PKCS#8, which every TLS stack reads.
  openssl pkcs8 -topk8 -nocrypt -in "$d/host.key.sec1" -out "$d/host.key"
  rm -f "$d/host.key.sec1"
  ext="$d/ext.cnf"
  cat > "$ext" <<EOF
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature,keyEncipherment
extendedKeyUsage=serverAuth,clientAuth
subjectAltName=DNS:$host
EOF
  openssl req -new -key "$d/host.key" -subj "/CN=$host" -out "$d/host.csr" 2>/dev/null
  openssl x509 -req -in "$d/host.csr" -CA "$out/ca/ca.pem" -CAkey "$out/ca/ca.key" -CAcreateserial \
    -days 825 -sha256 -extfile "$ext" -out "$d/host.pem" 2>/dev/null
  rm -f "$d/host.csr" "$ext"
  cp "$out/ca/ca.pem" "$d/ca.pem"
  echo "make-certs: $d (ca.pem, host.pem, host.key) for host $host"
done
