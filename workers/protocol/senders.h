// Who sent a sample. The coordinator binds every tomsweep/Worker id to the
// DDS participant that announced it and accepts that worker's Result,
// Progress and Dataset chunks only from that participant, never judging by
// the worker_id a sample claims (docs/security.md).
//
// Under DDS Security the participant is what authentication vouches for:
// Cyclone's handshake checks that bytes 0..5 of a participant's GUID are the
// hash of its certificate's subject, so a host cannot take another host's
// GUID; the coordinator's roster (its folder's peers/*.pem) turns that hash
// back into the subject for the log and marks revoked certificates
// (crl.pem). On an open domain the same check runs on the participant GUID.
//
// CampaignOwners is the workers' side: which coordinator's Job and Campaign
// samples a worker follows for each campaign.
//
// Not thread-safe: one Senders belongs to the coordinator's thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "workers/dds/dds.h"

namespace tom::protocol {

// Bytes 0..5 of the GUID that Cyclone 0.10's authentication plugin gives a
// participant whose certificate subject has this DER encoding: bit 0 set,
// then the first 47 bits of the subject's SHA-256.
std::array<uint8_t, 6> subject_guid_prefix(const std::vector<uint8_t>& subject_der);

// The certificates a coordinator knows, by the GUID prefix of their subject.
class Roster {
 public:
  struct Entry {
    std::string subject;  // RFC 2253, e.g. "CN=hostB,O=tomsweep"
    bool revoked = false;
  };
  Roster() = default;
  // Reads every dir/peers/*.pem and dir/crl.pem (each optional; a missing
  // peers/ gives an empty roster). Throws InputError naming a file that
  // is not a certificate or CRL.
  static Roster load(const std::string& dir);
  // Adds one PEM certificate; revoked if `crl_pem` (a PEM CRL, may be empty)
  // lists its serial. Throws InputError naming `what` on bad PEM.
  void add(const std::string& cert_pem, const std::string& crl_pem, const std::string& what);
  // The certificate whose subject gives g's first 6 bytes; nullptr if none.
  const Entry* find(const dds::Guid& g) const;
  std::size_t size() const { return by_prefix_.size(); }

 private:
  std::map<std::array<uint8_t, 6>, Entry> by_prefix_;
};

class Senders {
 public:
  // secure: the domain runs DDS Security, so a host is its certificate (GUID
  // bytes 0..5); otherwise a host is the name its tomsweep/Worker sample
  // claims (all an open domain has).
  Senders(bool secure, Roster roster);

  // The participant of the writer of a sample read by `reader`
  // (SampleInfo::publication); remembered per writer, so it still answers
  // after the writer left. nullopt if the writer was never seen matched.
  std::optional<dds::Guid> participant_of(const dds::ReaderBase& reader,
                                          dds::InstanceHandle publication);
  // Remembers the participant of every writer `reader` is matched with now,
  // so that a sample still names its sender when its writer left before the
  // sample was taken. Call it often (the coordinator: every loop).
  void learn(const dds::ReaderBase& reader);

  // Notes which participants have a writer matched on `worker_reader` (the
  // tomsweep/Worker reader) right now. A bound participant that has none
  // left has died (its lease ran out) even though its instance may still be
  // alive under a restarted worker's new writer of the same key. Call it
  // before taking Worker samples.
  void note_announcers(const dds::ReaderBase& worker_reader);
  // True if worker_id is bound to a participant that had no Worker writer
  // matched at the last note_announcers(): the worker is gone, whatever its
  // instance state says (a withdrawal or death right after an announcement
  // not yet taken shows on no sample of its own once that one is taken).
  bool departed(const std::string& worker_id) const;
  // A tomsweep/Worker sample for worker_id, claiming `host`, written by p.
  // Returns nullopt if p speaks for worker_id from now on; otherwise why not
  // (the id belongs to another live participant, or to a departed one on
  // another host, or p's certificate is revoked). A participant of the same
  // host takes over the id of one whose Worker writer is gone (a restarted
  // worker with a fixed --id), even before its instance ended.
  std::optional<std::string> announce(const std::string& worker_id, const std::string& host,
                                      const dds::Guid& p);
  // The worker's tomsweep/Worker instance ended (disposed, or no writer left):
  // its participant no longer holds the id, and a later participant of the
  // same host may take it over (a restarted worker re-sending its outbox).
  void gone(const std::string& worker_id);
  // nullopt if p may send samples as worker_id: p announced it, or it
  // departed and p is a live announced participant of the same host.
  // Otherwise why not, naming p as describe() does.
  std::optional<std::string> check(const std::string& worker_id, const dds::Guid& p) const;
  // The participant worker_id is bound to (live or departed); nullopt if it
  // never announced itself.
  std::optional<dds::Guid> participant(const std::string& worker_id) const;
  // True if p's certificate is in the roster as revoked.
  bool revoked(const dds::Guid& p) const;
  // p in words for the log: "participant <32 hex> (CN=...,O=tomsweep)", or
  // "(certificate not in this coordinator's peers/)", or "(no DDS Security)".
  std::string describe(const dds::Guid& p) const;
  // How many certificates the roster holds.
  std::size_t known_certificates() const { return roster_.size(); }
  // True the first time `key` is passed (to log a repeated forgery once).
  bool first_time(const std::string& key) { return once_.insert(key).second; }

 private:
  struct Binding {
    dds::Guid participant{};
    std::string host;  // what identifies its host: certificate prefix or claimed name
    bool live = true;
  };
  std::string host_of(const dds::Guid& p, const std::string& claimed) const;
  bool secure_;
  Roster roster_;
  std::map<std::string, Binding> workers_;
  std::map<dds::InstanceHandle, dds::Guid> writers_;
  std::set<dds::Guid> announcers_;  // participants with a Worker writer now
  bool announcers_known_ = false;   // note_announcers() was called
  std::set<std::string> once_;
};

// The GUID written as dds::to_hex writes it (32 hex digits); nullopt if
// `hex` is not one.
std::optional<dds::Guid> guid_from_hex(const std::string& hex);

// Which coordinator a worker follows for each campaign (one coordinator per
// campaign, docs/orchestration.md). A campaign belongs to the participant
// whose tomsweep/Campaign announcement of it was heard first, the same rule
// as the coordinator's own start-up check (a coordinator refuses to start
// while another one announces the campaign running). Another participant
// takes a campaign over only when its owner is gone (no Campaign writer left:
// it stopped, or its DDS lease ran out after a crash), or when it announces
// the same ledger (the same campaign start: the owner restarted on its
// ledger, which the ledger lock keeps to one process at a time).
//
// Not thread-safe: one CampaignOwners belongs to the worker's loop.
class CampaignOwners {
 public:
  struct Owner {
    dds::Guid participant{};
    std::string coordinator;      // as its Campaign samples name it ("host:pid")
    int64_t started_unix_ms = 0;  // the ledger's campaign start
  };
  enum class Verdict {
    kOwner,    // p owns the campaign: follow its samples
    kForeign,  // another participant owns it: ignore p's samples
    kUnbound,  // nobody announced the campaign yet
  };

  // A tomsweep/Campaign sample of `campaign` written by participant p.
  // Returns true if p owns the campaign from this sample on and did not
  // before (the caller then acts on what p sent so far).
  bool announce(const std::string& campaign, const std::string& coordinator,
                int64_t started_unix_ms, const dds::Guid& p);
  // Drops every owner whose participant is not in `present` (the participants
  // with a Campaign writer matched now); returns the owners dropped, by
  // campaign, so the next announcer of each can take over.
  std::map<std::string, Owner> keep_present(const std::set<dds::Guid>& present);
  Verdict judge(const std::string& campaign, const dds::Guid& p) const;
  // The owner of `campaign`; nullptr while it has none.
  const Owner* owner(const std::string& campaign) const;

 private:
  std::map<std::string, Owner> owners_;
};

}  // namespace tom::protocol
