#!/usr/bin/env bash
# Makes a TEST public-key infrastructure for KABouM's secure DDS profile (DDS Security 1.1,
# Cyclone's builtin PKI-DH authentication, access control and AES-GCM crypto plugins):
#   identity_ca.pem / permissions_ca.pem     two separate CAs (self-signed, EC P-256)
#   <role>/identity.pem, <role>/key.pem      one identity per role: daemon, executor, client
#   governance.p7s                           signed by the permissions CA: authenticated
#                                            participants only, encrypted discovery and data
#   <role>/permissions.p7s                   least privilege per role, by topic
#   rogue/...                                a client whose identity comes from ANOTHER CA,
#   client-noreq/...                         and a client lacking the request topic (for the
#                                            negative tests: it may only send commands and
#                                            read their replies)
#   <role>/cyclonedds.xml                    a ready Cyclone configuration per role (loopback
#                                            unicast discovery; TAG: Cyclone discovery tag)
# Usage: make-test-pki.sh OUT_DIR [DOMAIN_ID [TAG]]      Not for production keys.
# Needs openssl >= 1.1. About 13 openssl runs (EC P-256 keys): well under a second.
set -euo pipefail
out="${1:?usage: make-test-pki.sh OUT_DIR [DOMAIN_ID [TAG]]}"
domain="${2:-0}"
tag="${3:-}"
case "$domain" in ''|*[!0-9]*) echo "make-test-pki.sh: DOMAIN_ID '$domain' is not an integer 0..230" >&2; exit 2;; esac
case "$tag" in *[!A-Za-z0-9._-]*) echo "make-test-pki.sh: TAG '$tag' may only hold letters, digits, '.', '_', '-'" >&2; exit 2;; esac
command -v openssl >/dev/null || { echo "make-test-pki.sh: openssl not found (apt-get install openssl)" >&2; exit 3; }
plugins="${KABOUM_DDS_SECURITY_PLUGIN_DIR:-/usr/lib/x86_64-linux-gnu/libddsc0debian}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
cd "$out"

# Topic names: protocol/include/kaboum/protocol/topics.h is the authority (keep in step).
P="${KABOUM_TOPIC_PREFIX:-kaboum}"
not_before="2020-01-01T00:00:00"
not_after="2040-01-01T00:00:00"

# One openssl run makes a key and its self-signed CA certificate; an identity is a key + CSR
# piped into the CA's signature (no serial file: a random serial per certificate).
ec_key=(-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes)
make_ca() {  # name subject
  openssl req -x509 "${ec_key[@]}" -keyout "$1_key.pem" -sha256 -days 3650 -subj "$2" \
    -out "$1.pem" 2>/dev/null
}
make_identity() {  # dir CN ca
  mkdir -p "$1"
  openssl req -new "${ec_key[@]}" -keyout "$1/key.pem" -subj "/C=DE/O=KABouM test/CN=$2" 2>/dev/null |
    openssl x509 -req -CA "$3.pem" -CAkey "$3_key.pem" -set_serial "0x$(openssl rand -hex 8)" \
      -sha256 -days 3650 -out "$1/identity.pem" 2>/dev/null
}
sign() {  # in.xml out.p7s
  openssl smime -sign -in "$1" -text -out "$2" -signer permissions_ca.pem \
    -inkey permissions_ca_key.pem
}
grant() {  # dir CN publish-topics subscribe-topics
  local pub="" sub="" t
  for t in $3; do pub+="<topic>$t</topic>"; done
  for t in $4; do sub+="<topic>$t</topic>"; done
  cat > "$1/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$2">
      <subject_name>/C=DE/O=KABouM test/CN=$2</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id>$domain</id></domains>
        <publish><topics>$pub</topics></publish>
        <subscribe><topics>$sub</topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "$1/permissions.xml" "$1/permissions.p7s"
}
config() {  # dir identity-ca
  # Services (kaboumd, kaboum-exec) take a participant index among 16, clients none and
  # look for the services on those 16 ports (kaboum::protocol::LoopbackXml, DdsRole).
  case "$1" in
    daemon|executor) index="<ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>16</MaxAutoParticipantIndex>" ;;
    *) index="<ParticipantIndex>none</ParticipantIndex>
      <MaxAutoParticipantIndex>16</MaxAutoParticipantIndex>
      <SPDPInterval>1s</SPDPInterval>" ;;
  esac
  cat > "$1/cyclonedds.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      $index
      <Peers><Peer address="127.0.0.1"/></Peers>${tag:+
      <Tag>$tag</Tag>}
    </Discovery>
    <Security>
      <Authentication>
        <Library path="$plugins/libdds_security_auth.so" initFunction="init_authentication" finalizeFunction="finalize_authentication"/>
        <IdentityCA>file:$2</IdentityCA>
        <IdentityCertificate>file:$out/$1/identity.pem</IdentityCertificate>
        <PrivateKey>file:$out/$1/key.pem</PrivateKey>
      </Authentication>
      <AccessControl>
        <Library path="$plugins/libdds_security_ac.so" initFunction="init_access_control" finalizeFunction="finalize_access_control"/>
        <PermissionsCA>file:$out/permissions_ca.pem</PermissionsCA>
        <Governance>file:$out/governance.p7s</Governance>
        <Permissions>file:$out/$1/permissions.p7s</Permissions>
      </AccessControl>
      <Cryptographic>
        <Library path="$plugins/libdds_security_crypto.so" initFunction="init_crypto" finalizeFunction="finalize_crypto"/>
      </Cryptographic>
    </Security>
  </Domain>
</CycloneDDS>
XML
}

make_ca identity_ca "/C=DE/O=KABouM test/CN=KABouM identity CA"
make_ca permissions_ca "/C=DE/O=KABouM test/CN=KABouM permissions CA"
make_ca rogue_ca "/C=DE/O=Elsewhere/CN=Rogue CA"

cat > governance.xml <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id>$domain</id></domains>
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
XML
sign governance.xml governance.p7s

# Least privilege: what each role may publish / subscribe (topics.h names, "kaboum/...").
make_identity daemon kaboumd identity_ca
# The claim topic and the other daemons' plan_status: several kaboumd on one domain
# (kaboumd --cluster, docs/deploy.md, Several daemons); plan_status, plan_result and
# execution_status: kaboumd --http's live view, which runs with the daemon's identity.
# .ci/check_topic_permissions.sh checks every grant against the topics the code uses.
grant daemon kaboumd "$P/plan_status $P/plan_result $P/plan_branch $P/reply $P/claim" \
  "$P/plan_request $P/cancel $P/command $P/sensing $P/execution_status $P/scene_chunk $P/claim $P/plan_status $P/plan_result"
make_identity executor kaboum-exec identity_ca
grant executor kaboum-exec "$P/sensing $P/execution_status" "$P/plan_branch $P/plan_status"
make_identity client kaboum-client identity_ca
grant client kaboum-client "$P/plan_request $P/cancel $P/command $P/scene_chunk" \
  "$P/plan_status $P/plan_result $P/plan_branch $P/execution_status $P/reply"
make_identity client-noreq kaboum-client-noreq identity_ca
grant client-noreq kaboum-client-noreq "$P/command" "$P/reply"
make_identity rogue kaboum-client rogue_ca
cp client/permissions.p7s rogue/permissions.p7s
for role in daemon executor client client-noreq; do config "$role" "$out/identity_ca.pem"; done
config rogue "$out/rogue_ca.pem"
echo "test PKI for domain $domain written to $out (roles: daemon executor client client-noreq rogue)"
