// SPDX-License-Identifier: Apache-2.0
// The pose CSV and raw IMU CSV readers of the CLI (samples/common, docs/formats.md) on hostile
// text (issue 18 item 8): numbers are decimal, finite and in each column's range (1e-400 reads as
// 0, 1e400 and 1e308 m are refused), every malformed line is a clear error with its line number,
// and no message quotes the text of the file.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/angles_csv.hpp"
#include "common/csv_text.hpp"
#include "common/pose_csv.hpp"
#include "common/raw_imu_csv.hpp"

namespace {

// ---------------------------------------------------------------------------------------------
// Pose CSV

const std::string kPoseHeader = std::string(gk::pose_csv::kHeader) + "\n";

// A pose row with the given fields (defaults: a valid palm row at t_s 0.5).
std::string pose_row(const std::string &t = "0.5", const std::string &side = "left",
                     const std::string &joint = "palm", const std::string &px = "0.1",
                     const std::string &qw = "1") {
  return t + "," + side + "," + joint + "," + px + ",0.2,-0.3," + qw + ",0,0,0\n";
}

// Parses @p text, which must be refused at @p line with a message containing @p fragment; returns
// the message.
std::string pose_error(const std::string &text, std::size_t line, const std::string &fragment) {
  try {
    gk::pose_csv::parse(text, "pose.csv");
  } catch (const gk::pose_csv::PoseCsvError &e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("pose.csv", 0), 0u) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 200);
  return {};
}

TEST(PoseCsv, ReadsAValidFile) {
  const auto file =
      gk::pose_csv::parse(kPoseHeader + pose_row() + pose_row("0.5", "left", "wrist", "-1e-400") +
                              "0.5 , right,palm,1.5e-2,0,0,+1,0,0,0\r\n",
                          "pose.csv");
  ASSERT_EQ(file.frames.size(), 2u);
  EXPECT_DOUBLE_EQ(file.frames[0].joints[GK_JOINT_PALM].p_body_m[0], 0.1);
  EXPECT_EQ(file.frames[0].joints[GK_JOINT_WRIST].p_body_m[0], 0.0);  // underflow: 0
  EXPECT_TRUE(std::signbit(file.frames[0].joints[GK_JOINT_WRIST].p_body_m[0]));
  EXPECT_DOUBLE_EQ(file.frames[1].joints[GK_JOINT_PALM].p_body_m[0], 0.015);
}

TEST(PoseCsv, NumbersAreDecimalFiniteAndInRange) {
  const std::string h = kPoseHeader;
  pose_error(h + pose_row("0.5", "left", "palm", "1e400"), 2,
             "column 4 (px_m): beyond the range of a double");
  // The "export takes a 1e308 m position and exits 0 (within inf mm)".
  pose_error(h + pose_row("0.5", "left", "palm", "1e308"), 2,
             "column 4 (px_m): 1e+308 is outside [-100, 100] m");
  pose_error(h + pose_row("0.5", "left", "palm", "-100.5"), 2, "is outside [-100, 100] m");
  pose_error(h + pose_row("1e13"), 2, "column 1 (t_s): 10000000000000 is outside");
  for (const char *literal : {"nan", "-nan", "inf", "Infinity", "-INF", "NaN"}) {
    SCOPED_TRACE(literal);
    pose_error(h + pose_row("0.5", "left", "palm", literal), 2, "column 4 (px_m): NaN or infinity");
    pose_error(h + pose_row("0.5", "left", "palm", "0", literal), 2,
               "column 7 (qw): NaN or infinity");
    pose_error(h + pose_row(literal), 2, "column 1 (t_s): NaN or infinity");
  }
  pose_error(h + pose_row("0x1p-2"), 2, "column 1 (t_s): a hexadecimal number");
  pose_error(h + pose_row("0.5", "left", "palm", "1.2x"), 2,
             "column 4 (px_m): not a decimal number");
  pose_error(h + pose_row("0.5", "left", "palm", "0", "1e300"), 2,
             "column 7 (qw): 1e+300 is outside");
  pose_error(h + pose_row("0.5", "left", "palm", "0", "0.9"), 2, "not a unit quaternion");
}

TEST(PoseCsv, MessagesNeverQuoteTheText) {
  const std::string secret = "SeCrEt-bytes-of-etc-shadow";
  const std::string h = kPoseHeader;
  const std::vector<std::pair<std::string, std::size_t>> texts = {
      {h + pose_row(secret), 2},
      {h + pose_row("0.5", secret), 2},
      {h + pose_row("0.5", "left", secret), 2},
      {h + pose_row("0.5", "left", "palm", secret), 2},
      {h + pose_row("0.5", "left", "palm", "0." + secret), 2},
      {secret + "\n", 1},
      {h + secret + "," + pose_row(), 2},
      {h + secret + std::string(5000, 'x') + "\n", 2},
  };
  for (const auto &[text, line] : texts) {
    const std::string m = pose_error(text, line, "");
    EXPECT_EQ(m.find("SeCrEt"), std::string::npos) << m;
  }
}

TEST(PoseCsv, HostileTextGivesClearErrors) {
  const std::string h = kPoseHeader;
  pose_error("", 0, "empty input, no header line");
  pose_error(" \n\r\n\t\n", 0, "empty input, no header line");
  pose_error(h, 0, "no pose rows after the header");
  pose_error(h + "\n\n", 0, "no pose rows after the header");
  pose_error(h + pose_row() + std::string(100'000, '9') + "\n", 3, "line longer than 4096 bytes");
  pose_error(h + std::string("0.5,left,palm,0.1\0,0.2,-0.3,1,0,0,0\n", 36), 2,
             "a NUL byte at byte 18 of the line");
  pose_error(h + "0.5,left,palm,0.1,0.2,-0.3,1,0,0,0\r0.6,left,palm,0.1,0.2,-0.3,1,0,0,0\n", 2,
             "a carriage return (CR) at byte 35");
  pose_error(h + "0.5,left,palm,0.1,0.2,-0.3,1,0,0\n", 2, "9 fields, a pose CSV row has 10");
  pose_error(h + "0.5,left,palm,0.1,0.2,-0.3,1,0,0,0,7\n", 2, "11 fields, a pose CSV row has 10");
  pose_error("t_s,side,joint,px_m,px_m,pz_m,qw,qx,qy,qz\n" + pose_row(), 1,
             "not a pose CSV header: column 5 must be 'py_m'");
  pose_error(std::string(gk::pose_csv::kHeader) + ",qz\n" + pose_row(), 1,
             "header has 11 columns, a pose CSV has 10");
  pose_error(h + pose_row("0.5", "both"), 2, "column 2 (side): neither left nor right");
  pose_error(h + pose_row("0.5", "left", "knuckle"), 2, "column 3 (joint): not a joint name");
  pose_error(h + pose_row() + pose_row(), 3,
             "column 3 (joint): palm appears twice in frame t_s=0.5");
}

// ---------------------------------------------------------------------------------------------
// Raw IMU CSV

const std::string kRawHeader = std::string(gk::raw_imu_csv::kHeader) + "\n";

// The 18 rows of one frame of @p side at @p t; the hand's mag_x is @p mag_x.
std::string raw_frame(const std::string &t, const std::string &side = "left",
                      const std::string &mag_x = "44.5") {
  std::string out;
  for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
    out += t + "," + side + "," + gk_segment_name(static_cast<gk_segment>(u)) +
           ",0.01,-0.02,0.03,0.1,0.2,9.8," + (u == GK_SEGMENT_HAND ? mag_x : "44.5") + ",-20,10\n";
  }
  return out;
}

std::string raw_error(const std::string &text, std::size_t line, const std::string &fragment) {
  try {
    gk::raw_imu_csv::parse(text, "imu.csv");
  } catch (const gk::raw_imu_csv::RawImuCsvError &e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("imu.csv", 0), 0u) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 200);
  return {};
}

TEST(RawImuCsv, ReadsAValidFile) {
  std::string crlf = raw_frame("0.01", "right");
  for (std::size_t at = crlf.find('\n'); at != std::string::npos; at = crlf.find('\n', at + 2)) {
    crlf.insert(at, "\r");
  }
  const auto file = gk::raw_imu_csv::parse(
      kRawHeader + raw_frame("0", "left", "1e-400") + crlf + raw_frame("+1e-2", "left"), "imu.csv");
  ASSERT_EQ(file.frames.size(), 3u);
  EXPECT_EQ(file.side_frames[GK_SIDE_LEFT], 2u);
  EXPECT_EQ(file.frames[0].values[GK_SEGMENT_HAND][6], 0.0f);  // underflow: 0
  EXPECT_FLOAT_EQ(file.frames[0].values[GK_SEGMENT_FOREARM][6], 44.5f);
  EXPECT_EQ(file.frames[2].t_us, 10'000);
}

// docs/formats.md "CSV text": spaces and tabs around a field are ignored, the header's too (it
// was compared as a whole line: " t_s , side ,..." was refused as "12 columns, not 12").
TEST(RawImuCsv, SpacesAroundTheHeadersFieldsAreIgnored) {
  std::string spaced;
  for (char c : std::string(gk::raw_imu_csv::kHeader))
    spaced += c == ',' ? std::string(" ,\t") : std::string(1, c);
  spaced = " " + spaced + " \r\n";
  EXPECT_TRUE(gk::raw_imu_csv::is_header(spaced.substr(0, spaced.size() - 1)));
  const auto file = gk::raw_imu_csv::parse(spaced + raw_frame("0", "left"), "imu.csv");
  EXPECT_EQ(file.frames.size(), 1u);
  EXPECT_FALSE(gk::raw_imu_csv::is_header("t_s,side,unit"));
  raw_error(std::string(gk::raw_imu_csv::kHeader) + ", extra\n" + raw_frame("0", "left"), 1,
            "it has 13 columns, not 12");
}

TEST(RawImuCsv, NumbersAreDecimalFiniteAndInRange) {
  const std::string h = kRawHeader;
  // The hand is the third row of the frame: line 4.
  raw_error(h + raw_frame("0", "left", "1e400"), 4,
            "column 10 (mag_x_uT): beyond the range of a double");
  raw_error(h + raw_frame("0", "left", "3.5e38"), 4,
            "column 10 (mag_x_uT): 3.5e+38 is outside [-100000, 100000]");
  raw_error(h + raw_frame("0", "left", "100001"), 4, "is outside [-100000, 100000]");
  for (const char *literal : {"nan", "-nan", "inf", "-Infinity", "NAN"}) {
    SCOPED_TRACE(literal);
    raw_error(h + raw_frame("0", "left", literal), 4, "column 10 (mag_x_uT): NaN or infinity");
    raw_error(h + raw_frame(literal), 2, "column 1 (t_s): NaN or infinity");
  }
  raw_error(h + raw_frame("0", "left", "0X10"), 4, "column 10 (mag_x_uT): a hexadecimal number");
  raw_error(h + raw_frame("0", "left", "4 4"), 4, "column 10 (mag_x_uT): not a decimal number");
  raw_error(h + raw_frame("2e12"), 2, "column 1 (t_s): 2000000000000 is outside");
  std::string fast = raw_frame("0");
  fast.replace(fast.find("0.01"), 4, "1001");
  raw_error(h + fast, 2, "column 4 (gyr_x_rad_s): 1001 is outside [-1000, 1000]");
}

TEST(RawImuCsv, MessagesNeverQuoteTheText) {
  const std::string secret = "SeCrEt-bytes-of-etc-shadow";
  const std::string h = kRawHeader;
  std::string unit = raw_frame("0");
  unit.replace(unit.find("upper_arm"), 9, secret);
  std::string side = raw_frame("0");
  side.replace(side.find("left"), 4, secret);
  const std::vector<std::string> texts = {
      h + raw_frame(secret),          h + raw_frame("0", "left", secret), h + unit, h + side,
      secret + "\n" + raw_frame("0"), h + raw_frame("0." + secret),
  };
  for (const std::string &text : texts) {
    std::string m;
    try {
      gk::raw_imu_csv::parse(text, "imu.csv");
      ADD_FAILURE() << "accepted";
    } catch (const gk::raw_imu_csv::RawImuCsvError &e) {
      m = e.what();
    }
    EXPECT_EQ(m.find("SeCrEt"), std::string::npos) << m;
  }
}

TEST(RawImuCsv, HostileTextGivesClearErrors) {
  const std::string h = kRawHeader;
  raw_error("", 0, "empty file: no raw IMU CSV header");
  raw_error(h, 0, "no sample rows after the header");
  raw_error(h + "\r\n \n", 0, "no sample rows after the header");
  raw_error(h + raw_frame("0") + std::string(1 << 20, 'x'), 20, "line longer than 4096 bytes");
  raw_error(h + std::string("0,left,hand\0", 12) + raw_frame("0"), 2, "a NUL byte at byte 12");
  raw_error(h + "0,left,upper_arm,0,0,0,0,0,9.8,1,2,3\r" + raw_frame("0"), 2,
            "a carriage return (CR)");
  raw_error(h + "0,left,upper_arm,0,0,0,0,0,9.8,1,2\n", 2, "11 columns, expected 12");
  raw_error(h + "0,left,upper_arm,0,0,0,0,0,9.8,1,2,3,4\n", 2, "13 columns, expected 12");
  std::string duplicate = kRawHeader;
  duplicate.replace(duplicate.find("mag_y_uT"), 8, "mag_x_uT");
  raw_error(duplicate + raw_frame("0"), 1, "column 11 is not mag_y_uT");
  raw_error(std::string(gk::raw_imu_csv::kHeader) + ",mag_z_uT\n" + raw_frame("0"), 1,
            "it has 13 columns, not 12");
  raw_error("t_s,side,joint,px_m\n", 1, "this is a pose CSV");
  raw_error(h + raw_frame("0") + raw_frame("0"), 20,
            "unit upper_arm appears twice in the left "
            "frame at t_s=0 (first at line 2)");
  raw_error(h + raw_frame("0.5") + raw_frame("0.25"), 20,
            "the left frame at t_s=0.25 is not "
            "after the previous left frame at "
            "t_s=0.5 (line 2)");
  std::string lacking = raw_frame("0");
  lacking.erase(lacking.rfind("0,left,little_distal"));
  raw_error(h + lacking, 2, "the left frame at t_s=0 (lines 2-18) lacks units: little_distal");
}

// The shared number syntax on its own (csv_text.hpp).
// ---------------------------------------------------------------------------------------------
// Angles CSV (docs/formats.md "Angles CSV")

namespace ac = gk::angles_csv;

// A series of @p n frames at 100 Hz from @p t0_s: angle d of frame k is k + d / 100 deg.
ac::SideSeries series(std::size_t n, double t0_s, std::uint32_t valid = (1u << 27) - 1) {
  ac::SideSeries v;
  for (std::size_t k = 0; k < n; ++k) {
    ac::SideAngles a;
    a.t_s = t0_s + 0.01 * static_cast<double>(k);
    for (std::size_t d = 0; d < a.angles_deg.size(); ++d) {
      a.angles_deg[d] = static_cast<double>(k) + static_cast<double>(d) / 100.0;
    }
    a.dof_valid = valid;
    v.push_back(a);
  }
  return v;
}

std::string write(const ac::Table &t) {
  std::string text = ac::header(t.sides, t.convention) + "\n";
  for (std::size_t k = 0; k < t.t_s.size(); ++k) ac::append_row(text, t, k);
  return text;
}

std::string angles_error(const std::string &text, const std::string &fragment) {
  try {
    ac::parse(text, "angles.csv");
  } catch (const ac::AnglesCsvError &e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("SECRET"), std::string::npos) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 200);
  return {};
}

TEST(AnglesCsv, WritesAndReadsBothConventions) {
  for (std::uint32_t c : {ac::kForward, ac::kAnatomical}) {
    const std::array<ac::SideSeries, 2> in = {series(5, 1.0, 5), series(5, 1.000004)};
    const ac::Table t = ac::make_table(in, {GK_SIDE_LEFT, GK_SIDE_RIGHT}, c, 0, 100);
    ASSERT_EQ(t.t_s.size(), 5u);
    const std::string text = write(t);
    EXPECT_EQ(text.substr(0, text.find(',')), "t_s");
    EXPECT_TRUE(ac::is_header(text.substr(0, text.find('\n'))));
    const ac::Table back = ac::parse(text, "angles.csv");
    EXPECT_EQ(back.convention, c);
    ASSERT_EQ(back.sides.size(), 2u);
    ASSERT_EQ(back.t_s.size(), 5u);
    EXPECT_DOUBLE_EQ(back.rows[1][3].angles_deg[26], 3.26);
    EXPECT_EQ(back.rows[0][2].dof_valid, 5u);
    EXPECT_EQ(back.rows[1][2].dof_valid, (1u << 27) - 1);
  }
  // The names are the C API's.
  EXPECT_EQ(ac::column_name(GK_SIDE_RIGHT, ac::kForward, 3),
            std::string("right_") + gk_dof_name_in(GK_ANGLE_CONVENTION_FORWARD, 3) + "_deg");
  EXPECT_EQ(ac::column_name(GK_SIDE_LEFT, ac::kAnatomical, 4),
            std::string("left_") + gk_dof_name_in(GK_ANGLE_CONVENTION_ANATOMICAL, 4) + "_deg");
}

TEST(AnglesCsv, PairsTheGlovesFramesOverTheSpanBothHave) {
  // The right glove starts two frames later and ends one frame earlier: rows for the 7 shared
  // frames, no resampling.
  const std::array<ac::SideSeries, 2> in = {series(10, 0.0), series(7, 0.02)};
  bool resampled = true;
  const ac::Table t = ac::make_table(in, {GK_SIDE_LEFT, GK_SIDE_RIGHT}, 0, 0, 100, &resampled);
  EXPECT_FALSE(resampled);
  ASSERT_EQ(t.t_s.size(), 7u);
  EXPECT_DOUBLE_EQ(t.t_s.front(), 0.02);
  EXPECT_DOUBLE_EQ(t.rows[0][0].angles_deg[0], 2.0);
  EXPECT_DOUBLE_EQ(t.rows[1][0].angles_deg[0], 0.0);
  // Half a step apart: resampled onto the later glove's times, angles linear, the short way
  // round at +-180 deg; valid only where both frames around the time are.
  ac::SideSeries wrap = series(10, 0.0);
  wrap[0].angles_deg[0] = 179.0;
  wrap[1].angles_deg[0] = -179.0;
  wrap[1].dof_valid = 0;
  const ac::Table r = ac::make_table({wrap, series(3, 0.005)}, {GK_SIDE_LEFT, GK_SIDE_RIGHT}, 0, 0,
                                     100, &resampled);
  EXPECT_TRUE(resampled);
  ASSERT_GE(r.t_s.size(), 2u);
  EXPECT_DOUBLE_EQ(r.t_s[0], 0.005);
  EXPECT_NEAR(std::fabs(r.rows[0][0].angles_deg[0]), 180.0, 1e-9);  // +-180, not 0
  EXPECT_EQ(r.rows[0][0].dof_valid, 0u);
  EXPECT_EQ(r.rows[1][0].dof_valid, (1u << 27) - 1);  // that of the right glove's own frame
  // The row bound.
  EXPECT_THROW(ac::make_table({series(10, 0.0), {}}, {GK_SIDE_LEFT}, 0, 0, 9),
               std::invalid_argument);
}

TEST(AnglesCsv, HostileTextGivesClearErrors) {
  const ac::Table t = ac::make_table({series(3, 0.0), {}}, {GK_SIDE_LEFT}, 0, 0, 100);
  const std::string good = write(t);
  const std::string head = good.substr(0, good.find('\n') + 1);
  const std::string row = good.substr(head.size(), good.find('\n', head.size()) - head.size());
  angles_error("", "empty file");
  angles_error("x,y\n", "column 1 of the header must be t_s");
  angles_error("t_s,SECRET\n1\n", "column 2 of the header is no joint angle column");
  angles_error(head.substr(0, head.size() - 1) + ",SECRET\n", "header column 30");
  angles_error(head, "no rows after the header");
  angles_error(head + "SECRET" + row + "\n", "angles.csv:2: column 1 (t_s)");
  std::string nan_row = row;
  nan_row.replace(nan_row.find(',') + 1, 6, "nan");
  angles_error(head + nan_row + "\n", "angles.csv:2: column 2 (left_");
  angles_error(head + row + "\n" + row + "\n", "angles.csv:3: column 1 (t_s): time does not");
  angles_error(head + row + ",1\n", "expected 29 fields, found 30");
  angles_error(head + std::string(5000, '1') + "\n", "longer than 4096 bytes");
  angles_error(head + row.substr(0, 5) + std::string(1, '\0') + row.substr(6) + "\n", "a NUL byte");
  std::string big = row;
  big.replace(big.find(',') + 1, 1, "9999");
  angles_error(head + big + "\n", "beyond 3600 deg");
  std::string mask = row.substr(0, row.rfind(',')) + ",134217728";
  angles_error(head + mask + "\n", "not a bit mask of 27 angles");
}

TEST(CsvText, ParseDecimal) {
  const auto value = [](std::string_view text) {
    double v = -42.0;
    const std::string why = gk::csv::parse_decimal(text, v);
    EXPECT_EQ(why, "") << text;
    return v;
  };
  EXPECT_EQ(value("12"), 12.0);
  EXPECT_EQ(value("-1.5"), -1.5);
  EXPECT_EQ(value(".5"), 0.5);
  EXPECT_EQ(value("5."), 5.0);
  EXPECT_EQ(value("+7e-3"), 7e-3);
  EXPECT_EQ(value(" 1E+2\t"), 100.0);
  EXPECT_EQ(value("1.7976931348623157e308"), 1.7976931348623157e308);
  EXPECT_EQ(value("0e999999999999"), 0.0);
  EXPECT_EQ(value("0.000e-99999"), 0.0);
  EXPECT_EQ(value("1e-400"), 0.0);
  EXPECT_EQ(value("123456789e-333"), 0.0);  // magnitude 1e-325: below the smallest double
  EXPECT_EQ(value("0.0000000000000000001e-320"), 0.0);
  const auto why = [](std::string_view text) {
    double v = 0.0;
    return gk::csv::parse_decimal(text, v);
  };
  EXPECT_NE(why("1.8e308").find("beyond the range"), std::string::npos);
  EXPECT_NE(why("100000000000000000000e289").find("beyond the range"), std::string::npos);
  EXPECT_NE(why("0.001e312").find("beyond the range"), std::string::npos);
  EXPECT_NE(why("").find("empty field"), std::string::npos);
  EXPECT_NE(why("nan(0x7)").find("NaN or infinity"), std::string::npos);
  EXPECT_NE(why("infinity").find("NaN or infinity"), std::string::npos);
  EXPECT_NE(why("-0x1p3").find("hexadecimal"), std::string::npos);
  EXPECT_NE(why("1e+").find("an exponent without digits"), std::string::npos);
  EXPECT_NE(why("e5").find("not a decimal number"), std::string::npos);
}

}  // namespace
