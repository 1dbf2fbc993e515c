#!/usr/bin/env bash
# The secure profile's permissions against the topics the code uses, so a new topic cannot be
# forgotten in deploy/security: the permissions documents deploy/security/make-test-pki.sh
# writes (and signs) for the daemon, executor and client roles must grant exactly the topics
# each role's code publishes (protocol::Writer<M>) and subscribes (protocol::Reader<M>) — a
# topic used but not granted cannot even be created under the profile
# (DDS_RETCODE_NOT_ALLOWED_BY_SECURITY), a topic granted but unused is more privilege than
# the role needs. A message's topic comes from protocol/src/dds.cc's codecs and
# protocol/include/kaboum/protocol/topics.h. The code of a role: daemon = server/ and view/
# (kaboumd's live view runs in kaboumd with its identity), executor = drivers/, client =
# client/.
#   .ci/check_topic_permissions.sh [SOURCE_DIR]     exit 0: in step; 1: not (each difference
#                                                   printed); 77: openssl missing (skipped)
set -euo pipefail
root=$(cd "${1:-$(dirname "$0")/..}" && pwd)
command -v openssl > /dev/null || { echo "check_topic_permissions: openssl not found, skipped"; exit 77; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# message type -> topic name
declare -A name_of topic_of
while read -r constant name; do name_of[$constant]=$name; done < <(
  sed -n 's/.*inline constexpr const char\* \(k[A-Za-z]*\) = "\([^"]*\)".*/\1 \2/p' \
    "$root/protocol/include/kaboum/protocol/topics.h")
while read -r message constant; do topic_of[$message]=${name_of[$constant]:?no topic $constant}; done < <(
  sed -n 's/^KABOUM_CODEC(\([A-Za-z]*\), topic::\(k[A-Za-z]*\),.*/\1 \2/p' "$root/protocol/src/dds.cc")
[ "${#topic_of[@]}" -gt 0 ] || { echo "check_topic_permissions: no codecs found in protocol/src/dds.cc"; exit 1; }

# "publish TOPIC" / "subscribe TOPIC" lines of the code of folders $@
used() {
  local f
  for f in "$@"; do
    find -H "$root/$f" -name '*.cc' -o -name '*.h' | xargs grep -ohE '\b(Reader|Writer)<(protocol::)?[A-Z][A-Za-z]*>' || true
  done | sed -E 's/<(protocol::)?/ /; s/>$//' | sort -u | while read -r kind message; do
    [ -n "${topic_of[$message]:-}" ] || continue
    if [ "$kind" = Writer ]; then echo "publish ${topic_of[$message]}"; else echo "subscribe ${topic_of[$message]}"; fi
  done | sort -u
}
# the same lines from a permissions document
granted() {
  { tr -d '\n' < "$1" | sed -e 's/<publish>/\npublish /g' -e 's/<subscribe>/\nsubscribe /g'; echo; } |
    while read -r kind rest; do
      case "$kind" in publish|subscribe) ;; *) continue ;; esac
      echo "${rest%%</$kind>*}" | grep -o '<topic>[^<]*</topic>' | sed -e 's/<[^>]*>//g' -e "s/^/$kind /"
    done | sort -u
}

# Granted on purpose beyond the role's own code: a client may follow the branches as they are
# streamed (the client library's users; the security tests read them with the client
# identity to show that refused identities get none).
extra="client subscribe kaboum/plan_branch"

bash "$root/deploy/security/make-test-pki.sh" "$work/pki" > /dev/null
status=0
for role in daemon:server,view executor:drivers client:client; do
  name=${role%%:*}
  IFS=, read -r -a folders <<< "${role#*:}"
  used "${folders[@]}" > "$work/$name.used"
  granted "$work/pki/$name/permissions.xml" |
    { grep -vxF -f <(echo "$extra" | sed -n "s/^$name //p") || true; } > "$work/$name.granted"
  if ! diff -q "$work/$name.used" "$work/$name.granted" > /dev/null; then
    status=1
    comm -23 "$work/$name.used" "$work/$name.granted" | sed "s/^/$name: used but not granted: /"
    comm -13 "$work/$name.used" "$work/$name.granted" | sed "s/^/$name: granted but not used: /"
  fi
done
[ "$status" -eq 0 ] && echo "check_topic_permissions: the daemon, executor and client permissions match their code's topics"
exit "$status"
