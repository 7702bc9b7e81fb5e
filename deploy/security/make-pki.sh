#!/usr/bin/env bash
# DDS Security material for one tomsweep campaign (Cyclone's built-in plugins),
# least privilege: every host gets a role and a grant of its own.
#
#   deploy/security/make-pki.sh --ca CA [--days N] [--domains MIN-MAX] OUT HOST:ROLE...
#   deploy/security/make-pki.sh --ca CA [--days N] --revoke HOST OUT
#
# ROLE is coordinator, worker or monitor, or several joined by + (e.g.
# coordinator+worker for `tomsweep run --secure`). What each may publish and
# subscribe is in docs/security.md.
#
# Writes
#   CA/                 the campaign CA: ca.key, ca.pem, the issued certificates,
#                       the host list and the revocation database. Keep it on
#                       this machine only; it may not lie inside OUT.
#   OUT/HOST/           everything HOST needs, to copy there and pass to --secure:
#       ca.pem cert.pem key.pem governance.p7s permissions.p7s crl.pem
#       peers/*.pem     (coordinators only) every certificate the CA issued, so
#                       the coordinator can name senders and refuse revoked ones
# HOST gets an RSA-2048 key and a certificate "CN=HOST,O=tomsweep" (CA:FALSE,
# digitalSignature+keyEncipherment, valid 365 days or N if longer) and a grant
# for its role only, valid N days (default 30, a campaign's length).
# Every run re-signs the grants of every host the CA knows (renewal) and the
# CRL; new HOST:ROLE arguments add hosts or change their role. --revoke HOST
# revokes its certificate (crl.pem), drops its folder and grant; copy the
# new crl.pem (and peers/ to coordinators) to every host. With
# TOMSWEEP_CA_PASSPHRASE set when the CA is made, its key is encrypted and
# every run needs the variable. See docs/security.md.
set -euo pipefail

days=30
domains="0-230"
ca=""
revoke=""
usage="usage: make-pki.sh --ca CA [--days N] [--domains MIN-MAX] OUT HOST:ROLE...
       make-pki.sh --ca CA [--days N] --revoke HOST OUT"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --ca) ca="${2:-}"; shift 2 || { echo "$usage" >&2; exit 2; } ;;
    --days) days="${2:-}"; shift 2 || { echo "$usage" >&2; exit 2; } ;;
    --domains) domains="${2:-}"; shift 2 || { echo "$usage" >&2; exit 2; } ;;
    --revoke) revoke="${2:-}"; shift 2 || { echo "$usage" >&2; exit 2; } ;;
    -h|--help) sed -n '2,28p' "$0"; exit 0 ;;
    --) shift; break ;;
    -*) echo "make-pki.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
if [[ -z "$ca" ]]; then
  echo "make-pki.sh: --ca CA is required (the CA's folder, kept apart from the host folders)" >&2
  echo "$usage" >&2; exit 2
fi
if [[ -n "$revoke" && $# -ne 1 ]] || [[ -z "$revoke" && $# -lt 2 ]]; then
  echo "$usage" >&2; exit 2
fi
out="$1"; shift
if ! [[ "$days" =~ ^[0-9]+$ ]] || (( days < 1 )); then
  echo "make-pki.sh: --days must be a whole number >= 1 (got '$days')" >&2; exit 2
fi
if ! [[ "$domains" =~ ^([0-9]+)-([0-9]+)$ ]]; then
  echo "make-pki.sh: --domains must be MIN-MAX (got '$domains')" >&2; exit 2
fi
dmin="${BASH_REMATCH[1]}"; dmax="${BASH_REMATCH[2]}"
# Cyclone 0.10's access control refuses domain ids above 230 in both documents.
if (( dmin > dmax || dmax > 230 )); then
  echo "make-pki.sh: --domains $domains: need MIN <= MAX <= 230 (Cyclone's limit)" >&2; exit 2
fi
valid_name() { [[ "$1" =~ ^[A-Za-z0-9][A-Za-z0-9._-]*$ ]]; }
valid_roles() {
  local r
  IFS=+ read -ra parts <<<"$1"
  [[ ${#parts[@]} -gt 0 ]] || return 1
  for r in "${parts[@]}"; do
    case "$r" in coordinator|worker|monitor) ;; *) return 1 ;; esac
  done
}
declare -A new_roles=()
for arg in "$@"; do
  if ! [[ "$arg" == *:* ]]; then
    echo "make-pki.sh: '$arg': give HOST:ROLE (ROLE coordinator, worker or monitor)" >&2; exit 2
  fi
  h="${arg%%:*}"; r="${arg#*:}"
  if ! valid_name "$h"; then
    echo "make-pki.sh: host name '$h' may only hold letters, digits, . _ -" >&2; exit 2
  fi
  if ! valid_roles "$r"; then
    echo "make-pki.sh: '$arg': role '$r' is not coordinator, worker, monitor or a +-list of them" >&2
    exit 2
  fi
  new_roles[$h]="$r"
done
if [[ -n "$revoke" ]] && ! valid_name "$revoke"; then
  echo "make-pki.sh: host name '$revoke' may only hold letters, digits, . _ -" >&2; exit 2
fi
command -v openssl >/dev/null || { echo "make-pki.sh: openssl not found" >&2; exit 1; }

out="$(realpath -m "$out")"; ca="$(realpath -m "$ca")"
# The CA may not travel with the host folders (or hold them).
if [[ "$ca/" == "$out/"* || "$out/" == "$ca/"* ]]; then
  echo "make-pki.sh: --ca $ca and OUT $out must be separate folders, neither inside the other" >&2
  exit 2
fi
umask 077
mkdir -p "$out" "$ca"
mkdir -p "$ca/certs" "$ca/grants" "$ca/issued"
ca_key="$ca/ca.key"; ca_pem="$ca/ca.pem"; cnf="$ca/openssl.cnf"
[[ -f "$ca/index.txt" ]] || : >"$ca/index.txt"
[[ -f "$ca/serial" ]] || openssl rand -hex 8 >"$ca/serial"
[[ -f "$ca/crlnumber" ]] || echo 01 >"$ca/crlnumber"
[[ -f "$ca/hosts" ]] || : >"$ca/hosts"
cert_days=$(( days > 365 ? days : 365 ))
cat >"$cnf" <<EOF
[ca]
default_ca = tomsweep
[tomsweep]
database = $ca/index.txt
new_certs_dir = $ca/issued
certificate = $ca_pem
private_key = $ca_key
serial = $ca/serial
crlnumber = $ca/crlnumber
default_md = sha256
default_crl_days = $days
unique_subject = no
copy_extensions = none
preserve = yes
policy = any
[any]
organizationName = supplied
commonName = supplied
[host]
basicConstraints = critical,CA:FALSE
keyUsage = critical,digitalSignature,keyEncipherment
extendedKeyUsage = clientAuth,serverAuth
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid,issuer
[crl]
authorityKeyIdentifier = keyid
EOF
# Runs an openssl command quietly; on failure prints what it said and exits 1.
quiet() {
  local err
  if ! err="$("$@" 2>&1 >/dev/null)"; then
    echo "make-pki.sh: openssl $2 failed: $err" >&2
    exit 1
  fi
}
# The CA key is encrypted (AES-256) if TOMSWEEP_CA_PASSPHRASE is set when the
# CA is made; every later run then needs the same variable.
pass=()
if [[ -n "${TOMSWEEP_CA_PASSPHRASE:-}" ]]; then
  pass=(-passin env:TOMSWEEP_CA_PASSPHRASE)
  if [[ -f "$ca_key" ]] && ! openssl pkey -in "$ca_key" "${pass[@]}" -noout 2>/dev/null; then
    echo "make-pki.sh: TOMSWEEP_CA_PASSPHRASE does not open $ca_key" >&2; exit 2
  fi
elif [[ -f "$ca_key" ]] && grep -q ENCRYPTED "$ca_key"; then
  echo "make-pki.sh: $ca_key is encrypted: set TOMSWEEP_CA_PASSPHRASE" >&2; exit 2
fi
if [[ ! -f "$ca_key" ]]; then
  if [[ ${#pass[@]} -gt 0 ]]; then
    quiet openssl genrsa -aes256 -passout env:TOMSWEEP_CA_PASSPHRASE -out "$ca_key" 2048
  else
    quiet openssl genrsa -out "$ca_key" 2048
  fi
  openssl req -x509 -new -key "$ca_key" "${pass[@]}" -out "$ca_pem" -days 3650 -sha256 \
    -subj "/O=tomsweep/CN=tomsweep campaign CA $(date -u +%Y%m%dT%H%M%SZ)" \
    -addext "basicConstraints=critical,CA:TRUE,pathlen:0" \
    -addext "keyUsage=critical,digitalSignature,keyCertSign,cRLSign"
fi

# The host list: "HOST ROLES" per line.
roles_of() { awk -v h="$1" '$1 == h { print $2 }' "$ca/hosts"; }
set_roles() {
  awk -v h="$1" '$1 != h' "$ca/hosts" >"$ca/hosts.new"
  [[ -n "$2" ]] && echo "$1 $2" >>"$ca/hosts.new"
  mv "$ca/hosts.new" "$ca/hosts"
}

if [[ -n "$revoke" ]]; then
  if [[ -z "$(roles_of "$revoke")" ]]; then
    echo "make-pki.sh: --revoke $revoke: the CA in $ca has no such host" >&2; exit 2
  fi
  quiet openssl ca -batch -config "$cnf" "${pass[@]}" -revoke "$ca/certs/$revoke.pem"
  mv "$ca/certs/$revoke.pem" "$ca/certs/$revoke.revoked-$(date -u +%Y%m%dT%H%M%SZ).pem"
  set_roles "$revoke" ""
  rm -rf "${out:?}/$revoke" "$ca/grants/$revoke.xml"
fi
for h in "${!new_roles[@]}"; do set_roles "$h" "${new_roles[$h]}"; done

# Certificates: a new key for a host without one in OUT, a new certificate
# for a host whose key is new or whose certificate is gone.
while read -r h roles <&3; do
  [[ -z "$h" ]] && continue
  d="$out/$h"
  mkdir -p "$d"
  fresh=0
  if [[ ! -f "$d/key.pem" ]]; then
    quiet openssl genrsa -out "$d/key.pem" 2048
    fresh=1
  fi
  if (( fresh )) || [[ ! -f "$ca/certs/$h.pem" ]]; then
    if [[ -f "$ca/certs/$h.pem" ]]; then
      quiet openssl ca -batch -config "$cnf" "${pass[@]}" -revoke "$ca/certs/$h.pem"
      mv "$ca/certs/$h.pem" "$ca/certs/$h.replaced-$(date -u +%Y%m%dT%H%M%SZ).pem"
    fi
    openssl req -new -key "$d/key.pem" -out "$ca/$h.csr" -subj "/O=tomsweep/CN=$h"
    quiet openssl ca -batch -config "$cnf" "${pass[@]}" -extensions host -days "$cert_days" \
      -notext -in "$ca/$h.csr" -out "$ca/certs/$h.pem"
    rm -f "$ca/$h.csr"
  fi
  cp "$ca/certs/$h.pem" "$d/cert.pem"
done 3<"$ca/hosts"

quiet openssl ca -batch -config "$cnf" "${pass[@]}" -gencrl -crldays "$days" -crlexts crl \
  -out "$ca/crl.pem"

not_before="$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 hour')"
not_after="$(date -u +%Y-%m-%dT%H:%M:%S -d "+$days days")"

# Governance: only authenticated participants with a grant may join; every
# RTPS message, discovery, liveliness and every topic's data encrypted; each
# topic's readers and writers checked against the permissions.
cat >"$ca/governance.xml" <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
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
openssl smime -sign -in "$ca/governance.xml" -text -out "$ca/governance.p7s" \
  -signer "$ca_pem" -inkey "$ca_key" "${pass[@]}"

# The topic contract (docs/security.md): what each role writes and reads.
publishes() {
  case "$1" in
    coordinator) echo "tomsweep/Campaign tomsweep/Job tomsweep/Dataset" ;;
    worker) echo "tomsweep/Worker tomsweep/Progress tomsweep/Result tomsweep/Dataset" ;;
    monitor) echo "" ;;
  esac
}
subscribes() {
  case "$1" in
    # Campaign: a coordinator refuses to start beside another coordinator of
    # the same campaign (docs/orchestration.md), so it reads the topic too.
    coordinator) echo "tomsweep/Campaign tomsweep/Worker tomsweep/Progress tomsweep/Result tomsweep/Dataset" ;;
    worker) echo "tomsweep/Campaign tomsweep/Job tomsweep/Dataset" ;;
    monitor) echo "tomsweep/Campaign tomsweep/Job tomsweep/Worker tomsweep/Progress tomsweep/Result" ;;
  esac
}
topics_xml() {  # $1: publish or subscribe, then topic names (deduplicated)
  local kind="$1"; shift
  local list
  list="$(printf '%s\n' "$@" | sort -u | sed '/^$/d')"
  [[ -z "$list" ]] && return 0
  echo "        <$kind><topics>"
  while read -r t; do echo "          <topic>$t</topic>"; done <<<"$list"
  echo "        </topics></$kind>"
}

while read -r h roles <&3; do
  [[ -z "$h" ]] && continue
  d="$out/$h"
  subject="$(openssl x509 -noout -subject -nameopt RFC2253 -in "$d/cert.pem" | sed 's/^subject=//')"
  pubs=(); subs=()
  IFS=+ read -ra rs <<<"$roles"
  for r in "${rs[@]}"; do
    read -ra p <<<"$(publishes "$r")"; pubs+=("${p[@]}")
    read -ra s <<<"$(subscribes "$r")"; subs+=("${s[@]}")
  done
  {
    cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$h:$roles">
      <subject_name>$subject</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
EOF
    topics_xml publish "${pubs[@]}"
    topics_xml subscribe "${subs[@]}"
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$ca/grants/$h.xml"
  openssl smime -sign -in "$ca/grants/$h.xml" -text -out "$d/permissions.p7s" \
    -signer "$ca_pem" -inkey "$ca_key" "${pass[@]}"
  cp "$ca_pem" "$d/ca.pem"
  cp "$ca/governance.p7s" "$ca/crl.pem" "$d/"
  rm -rf "$d/peers"
  if [[ "+$roles+" == *+coordinator+* ]]; then
    mkdir -p "$d/peers"
    cp "$ca"/certs/*.pem "$d/peers/"
    chmod 0755 "$d/peers"
    chmod 0644 "$d"/peers/*.pem
  fi
  # Keys stay private (umask 077); certificates and signed documents are public.
  chmod 0755 "$d"
  chmod 0644 "$d/ca.pem" "$d/cert.pem" "$d/governance.p7s" "$d/permissions.p7s" "$d/crl.pem"
  chmod 0600 "$d/key.pem"
done 3<"$ca/hosts"
chmod 0755 "$out"
chmod 0700 "$ca"
echo "make-pki.sh: CA in $ca (keep it here); host folders:" \
  $(while read -r h roles; do [[ -n "$h" ]] && echo "$out/$h ($roles)"; done <"$ca/hosts")
