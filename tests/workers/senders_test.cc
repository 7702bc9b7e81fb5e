// workers/protocol/senders.h: which participant may speak for which worker, and how
// a certified participant's GUID names its certificate. DDS domains kSenders
// (participants only, no peers: no handshake).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "sim/base/error.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/protocol/protocol.h"
#include "workers/protocol/senders.h"

namespace tom::protocol {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kSenders;

namespace fs = std::filesystem;

dds::Guid guid(uint8_t host, uint8_t process) {
  dds::Guid g{};
  for (int i = 0; i < 6; ++i) g[i] = host;
  for (int i = 6; i < 12; ++i) g[i] = process;
  g[15] = 0xc1;
  return g;
}

TEST(Senders, AWorkerIdBelongsToTheParticipantThatAnnouncedItFirst) {
  Senders s(false, Roster());
  const dds::Guid a = guid(1, 1), b = guid(2, 2);
  EXPECT_EQ(s.announce("w1", "hostA", a), std::nullopt);
  EXPECT_EQ(s.announce("w1", "hostA", a), std::nullopt);  // its own updates
  EXPECT_EQ(s.check("w1", a), std::nullopt);
  const std::string why = s.check("w1", b).value_or("");
  EXPECT_NE(why.find(dds::to_hex(b)), std::string::npos) << why;  // names the real sender
  EXPECT_NE(why.find("w1"), std::string::npos) << why;
  // Another participant cannot take a live worker's id, even claiming its host.
  EXPECT_NE(s.announce("w1", "hostA", b), std::nullopt);
  EXPECT_NE(s.check("w1", b), std::nullopt);
  EXPECT_NE(s.check("never-announced", a), std::nullopt);
}

TEST(Senders, ADepartedWorkersIdPassesOnlyToALiveParticipantOfTheSameHost) {
  Senders s(false, Roster());
  const dds::Guid old = guid(1, 1), restarted = guid(1, 2), stranger = guid(3, 3);
  ASSERT_EQ(s.announce("hostA:100", "hostA", old), std::nullopt);
  s.gone("hostA:100");
  // Not announced yet: nobody speaks for the departed worker.
  EXPECT_NE(s.check("hostA:100", restarted), std::nullopt);
  // The worker restarted on hostA re-sends its outbox as the old id.
  ASSERT_EQ(s.announce("hostA:200", "hostA", restarted), std::nullopt);
  EXPECT_EQ(s.check("hostA:100", restarted), std::nullopt);
  ASSERT_EQ(s.announce("hostC:300", "hostC", stranger), std::nullopt);
  EXPECT_NE(s.check("hostA:100", stranger), std::nullopt);
  EXPECT_NE(s.announce("hostA:100", "hostC", stranger), std::nullopt);
  // A named worker restarted on its host takes its id back.
  EXPECT_EQ(s.announce("hostA:100", "hostA", restarted), std::nullopt);
  EXPECT_NE(s.check("hostA:100", old), std::nullopt);
}

TEST(Senders, UnderSecurityAHostIsItsCertificateNotTheNameItClaims) {
  Senders s(true, Roster());
  const dds::Guid old = guid(1, 1), same_cert = guid(1, 2), other_cert = guid(2, 3);
  ASSERT_EQ(s.announce("w", "hostA", old), std::nullopt);
  s.gone("w");
  ASSERT_EQ(s.announce("x", "somewhere", same_cert), std::nullopt);
  EXPECT_EQ(s.check("w", same_cert), std::nullopt);  // same certificate, whatever it claims
  ASSERT_EQ(s.announce("y", "hostA", other_cert), std::nullopt);
  EXPECT_NE(s.check("w", other_cert), std::nullopt);  // claims hostA, has another certificate
  EXPECT_NE(s.describe(other_cert).find("not in this coordinator's peers/"), std::string::npos);
}

// A worker may write its result and exit before the coordinator takes it:
// learn() remembers every matched writer's participant, so the sample still
// names its sender. DDS domain kDomains[3], in the clear.
TEST(Senders, ASampleStillNamesItsSenderAfterTheWriterLeftIfItWasLearnt) {
  const std::string config = dds::local_config();
  dds::Participant reader_side(kDomains[3], config);
  dds::Topic<protocol::Result> tr(reader_side);
  dds::Reader<protocol::Result> reader(reader_side, tr, protocol::qos::result());
  Senders s(false, Roster());
  dds::Guid writer_guid{};
  {
    dds::Participant writer_side(kDomains[3], config);
    writer_guid = writer_side.guid();
    dds::Topic<protocol::Result> tw(writer_side);
    dds::Writer<protocol::Result> writer(writer_side, tw, protocol::qos::result());
    ASSERT_TRUE(writer.wait_for_matched(1, std::chrono::seconds(10)));
    ASSERT_TRUE(reader.wait_for_matched(1, std::chrono::seconds(10)));
    s.learn(reader);
    protocol::Result r;
    r.job_id = "j";
    r.attempt = 1;
    writer.write(r);
    ASSERT_TRUE(writer.wait_for_acks(std::chrono::seconds(10)));
  }  // the writer and its participant are gone
  ASSERT_TRUE(e2e::eventually(10, [&] { return reader.matched_status().current == 0; }));
  ASSERT_TRUE(reader.wait_for_data(std::chrono::seconds(5)));
  auto samples = reader.take();
  ASSERT_FALSE(samples.empty());
  EXPECT_FALSE(reader.writer_participant(samples[0].info.publication));  // DDS forgot it
  const auto from = s.participant_of(reader, samples[0].info.publication);
  ASSERT_TRUE(from);
  EXPECT_EQ(*from, writer_guid);
  EXPECT_NE(*from, reader_side.guid());
}

// A worker restarted with the same --id gets a new participant while the
// killed one's instance may still look alive: once the old participant has
// no Worker writer left, a participant of the same host takes the id over;
// one claiming another host does not. DDS domain kDomains[2], in the clear.
TEST(Senders, ARestartedWorkerOfTheSameHostTakesOverItsIdOnceTheOldParticipantIsGone) {
  const std::string config = dds::local_config();
  dds::Participant coord(kDomains[2], config);
  dds::Topic<protocol::Worker> t(coord);
  dds::Reader<protocol::Worker> reader(coord, t, protocol::qos::worker_reader());
  Senders s(false, Roster());
  dds::Participant restarted(kDomains[2], config);
  dds::Topic<protocol::Worker> tr(restarted);
  dds::Writer<protocol::Worker> wr(restarted, tr, protocol::qos::worker());
  dds::Guid old_guid{};
  {
    dds::Participant old(kDomains[2], config);
    old_guid = old.guid();
    dds::Topic<protocol::Worker> to(old);
    dds::Writer<protocol::Worker> wo(old, to, protocol::qos::worker());
    ASSERT_TRUE(reader.wait_for_matched(2, std::chrono::seconds(10)));
    s.note_announcers(reader);
    ASSERT_EQ(s.announce("fixed", "hostA", old_guid), std::nullopt);
    EXPECT_FALSE(s.departed("fixed"));
    EXPECT_FALSE(s.departed("never-announced"));
    // While the old participant still has its writer, the id stays its own.
    EXPECT_NE(s.announce("fixed", "hostA", restarted.guid()), std::nullopt);
  }  // the old worker's process is gone
  ASSERT_TRUE(e2e::eventually(10, [&] { return reader.matched_status().current == 1; }));
  s.note_announcers(reader);
  EXPECT_TRUE(s.departed("fixed")) << "gone, although its instance never said so";
  EXPECT_NE(s.announce("fixed", "hostC", restarted.guid()), std::nullopt) << "another host";
  EXPECT_EQ(s.announce("fixed", "hostA", restarted.guid()), std::nullopt);
  EXPECT_FALSE(s.departed("fixed")) << "the restarted participant holds it now";
  EXPECT_EQ(s.check("fixed", restarted.guid()), std::nullopt);
  EXPECT_NE(s.check("fixed", old_guid), std::nullopt)
      << "the old participant speaks for it no more";
}

TEST(CampaignOwners, ACampaignBelongsToItsFirstAnnouncerAndOthersAreForeign) {
  CampaignOwners o;
  const dds::Guid first = guid(1, 1), rival = guid(2, 2);
  EXPECT_EQ(o.judge("c1", first), CampaignOwners::Verdict::kUnbound);
  EXPECT_TRUE(o.announce("c1", "hostA:1", 1000, first));
  EXPECT_FALSE(o.announce("c1", "hostA:1", 1000, first)) << "its own updates";
  EXPECT_EQ(o.judge("c1", first), CampaignOwners::Verdict::kOwner);
  // A rival with its own ledger (another campaign start) takes nothing over.
  EXPECT_FALSE(o.announce("c1", "hostB:2", 2000, rival));
  EXPECT_EQ(o.judge("c1", rival), CampaignOwners::Verdict::kForeign);
  EXPECT_EQ(o.owner("c1")->coordinator, "hostA:1");
  // Another campaign is bound on its own.
  EXPECT_TRUE(o.announce("c2", "hostB:2", 2000, rival));
  EXPECT_EQ(o.judge("c2", rival), CampaignOwners::Verdict::kOwner);
  EXPECT_EQ(o.judge("c2", first), CampaignOwners::Verdict::kForeign);
  EXPECT_EQ(o.owner("c3"), nullptr);
}

TEST(CampaignOwners, TheOwnerChangesOnlyWhenItIsGoneOrRestartedOnItsLedger) {
  CampaignOwners o;
  const dds::Guid owner = guid(1, 1), rival = guid(2, 2), restarted = guid(1, 3);
  ASSERT_TRUE(o.announce("c", "hostA:1", 1000, owner));
  // The owner restarted on its ledger (same campaign start): at once, before
  // the killed process's DDS lease runs out.
  EXPECT_TRUE(o.announce("c", "hostA:3", 1000, restarted));
  EXPECT_EQ(o.judge("c", owner), CampaignOwners::Verdict::kForeign);
  // Gone: dropped, and the next announcer owns it.
  const auto dropped = o.keep_present({owner, rival});
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped.at("c").coordinator, "hostA:3");
  EXPECT_EQ(o.judge("c", rival), CampaignOwners::Verdict::kUnbound);
  EXPECT_TRUE(o.announce("c", "hostB:2", 2000, rival));
  EXPECT_TRUE(o.keep_present({rival}).empty());
  EXPECT_FALSE(o.announce("c", "hostA:1", 1000, owner)) << "the first owner is back: too late";
  EXPECT_EQ(o.judge("c", rival), CampaignOwners::Verdict::kOwner);
}

TEST(Senders, AGuidPrefixIsOnlyAFlagBitAndTheSubjectHash) {
  // SHA-256 of the empty string starts e3 b0 c4 42 98 fc: shifted right by
  // one bit with the top bit set.
  const auto p = subject_guid_prefix({});
  const uint8_t want[6] = {0xf1, 0xd8, 0x62, 0x21, 0x4c, 0x7e};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(p[i], want[i]) << i;
}

// The GUID Cyclone's authentication gives a certified participant is the one
// the roster derives from the certificate, so a log names the subject; a
// revoked certificate is marked. Needs openssl and the security plugins.
TEST(Senders, ACertifiedParticipantIsNamedByItsCertificateAndARevokedOneIsMarked) {
  if (std::system("command -v openssl >/dev/null") != 0) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("senders");
  std::string out;
  const std::string pki =
      std::string(TOM_SOURCE_DIR) + "/deploy/security/make-pki.sh --ca " + dir + "/ca ";
  ASSERT_EQ(e2e::sh(pki + dir + "/hosts coord:coordinator gone:worker", &out), 0) << out;
  fs::copy(dir + "/hosts/gone", dir + "/saved-gone", fs::copy_options::recursive);
  ASSERT_EQ(e2e::sh(pki + "--revoke gone " + dir + "/hosts", &out), 0) << out;

  const auto config = [](const std::string& folder) {
    return dds::join_configs(
        {dds::local_config(), dds::security_config(dds::security_files(folder))});
  };
  const Roster roster = Roster::load(dir + "/hosts/coord");
  EXPECT_EQ(roster.size(), 2u);
  Senders s(true, roster);
  {
    dds::Participant coord(kDomains[0], config(dir + "/hosts/coord"));
    const Roster::Entry* e = roster.find(coord.guid());
    ASSERT_NE(e, nullptr) << dds::to_hex(coord.guid());
    EXPECT_EQ(e->subject, "CN=coord,O=tomsweep");
    EXPECT_FALSE(e->revoked);
    EXPECT_NE(s.describe(coord.guid()).find("(CN=coord,O=tomsweep)"), std::string::npos);
  }
  // The revoked host's saved folder still makes a participant (its own old
  // CRL); the coordinator's roster knows it as revoked and refuses it.
  dds::Participant gone(kDomains[1], config(dir + "/saved-gone"));
  const Roster::Entry* e = roster.find(gone.guid());
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->subject, "CN=gone,O=tomsweep");
  EXPECT_TRUE(e->revoked);
  EXPECT_TRUE(s.revoked(gone.guid()));
  EXPECT_NE(s.announce("gone:1", "gone", gone.guid()), std::nullopt);
  EXPECT_NE(s.check("gone:1", gone.guid()).value_or("").find("revoked certificate CN=gone"),
            std::string::npos);
  EXPECT_THROW(
      {
        Roster r;
        r.add("not a certificate", "", "peers/x.pem");
      },
      InputError);
}

}  // namespace
}  // namespace tom::protocol
