#!/usr/bin/env bash
# DDS Security material for one tomsweep campaign (Cyclone's built-in plugins).
#
#   deploy/security/make-pki.sh [--days N] [--domains MIN-MAX] OUT HOST...
#
# Writes
#   OUT/ca/ca.key, ca.pem          the campaign CA (keep ca.key on this machine only)
#   OUT/governance.xml, .p7s       who may join and how data is protected, signed by the CA
#   OUT/permissions.xml, .p7s      one grant per HOST (its certificate subject), signed by the CA
#   OUT/HOST/                      everything HOST needs, to copy there and pass to --secure:
#       ca.pem cert.pem key.pem governance.p7s permissions.p7s
# Every HOST gets an RSA-2048 key and a certificate with subject
# "CN=HOST,O=tomsweep". HOST is a name of your choice (usually the host name:
# `tomsweep ... --secure OUT` on a shared file system then finds OUT/$(hostname)).
# Running it again on the same OUT keeps the CA and the existing host keys and
# re-signs the documents, so a host can be added later. See docs/deploy.md.
set -euo pipefail

days=3650
domains="0-230"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --days) days="$2"; shift 2 ;;
    --domains) domains="$2"; shift 2 ;;
    -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
    --) shift; break ;;
    -*) echo "make-pki.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
if [[ $# -lt 2 ]]; then
  echo "usage: make-pki.sh [--days N] [--domains MIN-MAX] OUT HOST..." >&2
  exit 2
fi
out="$1"; shift
if ! [[ "$domains" =~ ^([0-9]+)-([0-9]+)$ ]]; then
  echo "make-pki.sh: --domains must be MIN-MAX (got '$domains')" >&2; exit 2
fi
dmin="${BASH_REMATCH[1]}"; dmax="${BASH_REMATCH[2]}"
# Cyclone 0.10's access control refuses domain ids above 230 in both documents.
if (( dmin > dmax || dmax > 230 )); then
  echo "make-pki.sh: --domains $domains: need MIN <= MAX <= 230 (Cyclone's limit)" >&2; exit 2
fi
for h in "$@"; do
  if ! [[ "$h" =~ ^[A-Za-z0-9][A-Za-z0-9._-]*$ ]]; then
    echo "make-pki.sh: host name '$h' may only hold letters, digits, . _ -" >&2; exit 2
  fi
  if [[ "$h" == ca ]]; then echo "make-pki.sh: 'ca' is reserved" >&2; exit 2; fi
done
command -v openssl >/dev/null || { echo "make-pki.sh: openssl not found" >&2; exit 1; }

umask 077
mkdir -p "$out/ca"
ca_key="$out/ca/ca.key"; ca_pem="$out/ca/ca.pem"
if [[ ! -f "$ca_key" ]]; then
  openssl genrsa -out "$ca_key" 2048 2>/dev/null
  openssl req -x509 -new -key "$ca_key" -out "$ca_pem" -days "$days" -sha256 \
    -subj "/O=tomsweep/CN=tomsweep campaign CA $(date -u +%Y%m%dT%H%M%SZ)"
fi

for h in "$@"; do
  d="$out/$h"
  mkdir -p "$d"
  if [[ ! -f "$d/key.pem" ]]; then
    openssl genrsa -out "$d/key.pem" 2048 2>/dev/null
  fi
  if [[ ! -f "$d/cert.pem" ]]; then
    openssl req -new -key "$d/key.pem" -out "$d/cert.csr" -subj "/O=tomsweep/CN=$h"
    openssl x509 -req -in "$d/cert.csr" -CA "$ca_pem" -CAkey "$ca_key" -CAcreateserial \
      -out "$d/cert.pem" -days "$days" -sha256 2>/dev/null
    rm -f "$d/cert.csr"
  fi
done

not_before="$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')"
not_after="$(date -u +%Y-%m-%dT%H:%M:%S -d "+$days days")"

# Governance: only authenticated participants with a grant may join; discovery,
# liveliness and every topic's data encrypted; each topic's readers and writers
# checked against the permissions.
cat >"$out/governance.xml" <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF

# Permissions: one grant per host that has a folder in OUT (so hosts added in
# an earlier run keep theirs), allowing the tomsweep topics on the domains.
{
  cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
EOF
  for d in "$out"/*/; do
    h="$(basename "$d")"
    [[ "$h" == ca || ! -f "$d/cert.pem" ]] && continue
    subject="$(openssl x509 -noout -subject -nameopt RFC2253 -in "$d/cert.pem" | sed 's/^subject=//')"
    cat <<EOF
    <grant name="$h">
      <subject_name>$subject</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
        <publish><topics><topic>tomsweep/*</topic></topics></publish>
        <subscribe><topics><topic>tomsweep/*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
EOF
  done
  cat <<EOF
  </permissions>
</dds>
EOF
} >"$out/permissions.xml"

for doc in governance permissions; do
  openssl smime -sign -in "$out/$doc.xml" -text -out "$out/$doc.p7s" \
    -signer "$ca_pem" -inkey "$ca_key"
done

for d in "$out"/*/; do
  h="$(basename "$d")"
  [[ "$h" == ca || ! -f "$d/cert.pem" ]] && continue
  cp "$ca_pem" "$d/ca.pem"
  cp "$out/governance.p7s" "$out/permissions.p7s" "$d/"
done
# Keys stay private (umask 077); certificates and signed documents are public.
chmod 0755 "$out" "$out"/*/ 2>/dev/null || true
chmod 0644 "$out"/*.xml "$out"/*.p7s "$out"/*/ca.pem "$out"/*/cert.pem "$out"/*/*.p7s
chmod 0700 "$out/ca"
echo "make-pki.sh: CA in $out/ca, host folders:" $(for d in "$out"/*/; do h="$(basename "$d")"; [[ "$h" != ca ]] && echo "$out/$h"; done)
