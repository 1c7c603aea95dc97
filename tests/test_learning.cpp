// Learning against its oracles: LIBSVM's own svm-scale, svm-train and svm-predict (Debian's
// libsvm-tools) on the same data; chi-square and two-part kernels against a direct kernel
// computation written here; the bad inputs each a clear error.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <set>

#include <catch2/catch.hpp>
#include <libsvm/svm.h>

#include "../plugins/common/svm_model.hpp"
#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {
std::string learn_graph(const std::string& train_params, const std::string& data_params = "",
                        const std::string& predict_params = "") {
  return R"(<graph seed="5">
  <node id="data" stage="test.samples">)" + (data_params.find("\"n\"") == std::string::npos ? std::string("<param name=\"n\" value=\"500\"/>") : std::string()) + data_params + R"(</node>
  <node id="test" stage="test.samples"><param name="n" value="300"/></node>
  <node id="train" stage="svm.train">)" + train_params + R"(<input port="samples" from="data.samples"/></node>
  <node id="predict" stage="svm.predict">)" + predict_params + R"(<input port="model" from="train.model"/>
    <input port="samples" from="test.samples"/><input port="candidates" from="test.candidates"/></node>
</graph>)";
}

// LIBSVM text format, zeros omitted (as svm-scale writes), full precision.
void write_libsvm(const std::string& path, const svm::ModelData& m, const Samples& s, bool scaled) {
  std::ofstream o(path);
  std::vector<double> x(m.dim);
  char buf[64];
  for (std::size_t r = 0; r < s.rows(); ++r) {
    if (scaled) m.scaling.apply(s.row(r), x.data(), m.dim);
    else for (uint32_t k = 0; k < m.dim; ++k) x[k] = s.row(r)[k];
    o << (s.y[r] > 0 ? "+1" : "-1");
    for (uint32_t k = 0; k < m.dim; ++k)
      if (x[k] != 0) {
        std::snprintf(buf, sizeof buf, " %u:%.17g", k + 1, x[k]);
        o << buf;
      }
    o << "\n";
  }
}

std::vector<std::vector<double>> read_libsvm_dense(const std::string& path, uint32_t dim) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string tok;
    ss >> tok;
    std::vector<double> r(dim, 0.0);
    while (ss >> tok) {
      auto c = tok.find(':');
      r[std::stoul(tok.substr(0, c)) - 1] = std::stod(tok.substr(c + 1));
    }
    rows.push_back(r);
  }
  return rows;
}

int sh(const std::string& cmd) { return std::system((cmd + (cmd.find(" > ") == std::string::npos ? " > /dev/null" : "") + " 2>/dev/null").c_str()); }
}  // namespace

TEST_CASE("scaling matches svm-scale, linear and RBF models match svm-train, predictions match svm-predict", "[learning][oracle]") {
  REQUIRE(sh("command -v svm-train && command -v svm-predict && command -v svm-scale") == 0);
  for (std::string kernel : {"linear", "rbf"}) {
    TempDir t;
    auto g = run_graph_with(full_registry(), t, learn_graph(
        "<param name=\"kernel\" value=\"" + kernel + "\"/><param name=\"C\" value=\"2\"/><param name=\"gamma\" value=\"0.25\"/>"
        "<param name=\"weight_positive\" value=\"3\"/>", "", "<param name=\"method\" value=\"exact\"/>"));
    INFO(kernel << ": " << g.res.error << g.log);
    REQUIRE(g.res.ok);
    auto model = g.get<Model>("train", "model");
    auto m = svm::ModelData::deserialize(model->payload);
    auto train = g.get<Samples>("data", "samples");
    auto test = g.get<Samples>("test", "samples");
    // svm-scale -l -1 -u 1 on the raw training data gives our scaled values.
    write_libsvm(t / "raw.txt", m, *train, false);
    REQUIRE(sh("svm-scale -l -1 -u 1 " + t / "raw.txt" + " > " + t / "scaled_by_svm_scale.txt") == 0);
    auto theirs = read_libsvm_dense(t / "scaled_by_svm_scale.txt", m.dim);
    REQUIRE(theirs.size() == train->rows());
    std::vector<double> ours(m.dim);
    double worst = 0;
    for (std::size_t r = 0; r < train->rows(); ++r) {
      m.scaling.apply(train->row(r), ours.data(), m.dim);
      for (uint32_t k = 0; k < m.dim; ++k) worst = std::max(worst, std::fabs(ours[k] - theirs[r][k]));
    }
    CHECK(worst < 1e-5);  // svm-scale prints 6 significant digits
    // svm-train on exactly our scaled data.
    write_libsvm(t / "train.txt", m, *train, true);
    write_libsvm(t / "test.txt", m, *test, true);
    std::string t_flag = kernel == "linear" ? "0" : "2";
    REQUIRE(sh("svm-train -s 0 -t " + t_flag + " -c 2 -g 0.25 -w1 3 -w-1 1 -b 1 -m 500 -e 0.001 " + t / "train.txt" + " " +
               t / "cli.model") == 0);
    if (const char* d = std::getenv("CTX3D_KEEP_ORACLE")) {  // for debugging a mismatch
      sh("cp " + t / "train.txt" + " " + t / "cli.model" + " " + d);
      std::ofstream(std::string(d) + "/ours_" + kernel + ".model") << m.libsvm_text;
    }
    svm_model* cli = svm_load_model((t / "cli.model").c_str());
    REQUIRE(cli);
    CHECK(cli->l == static_cast<int>(m.nsv()));
    CHECK(cli->label[0] == m.label0);
    CHECK(cli->rho[0] == Approx(m.rho).margin(1e-9));
    CHECK(cli->probA[0] == Approx(m.prob_a).margin(1e-9));
    CHECK(cli->probB[0] == Approx(m.prob_b).margin(1e-9));
    double coef_diff = 0, sv_diff = 0;
    for (int i = 0; i < cli->l && i < static_cast<int>(m.nsv()); ++i) {
      coef_diff = std::max(coef_diff, std::fabs(cli->sv_coef[0][i] - m.coef[i]));
      std::vector<double> sv(m.dim, 0.0);
      for (auto* n = cli->SV[i]; n->index != -1; ++n) sv[n->index - 1] = n->value;
      for (uint32_t k = 0; k < m.dim; ++k) sv_diff = std::max(sv_diff, std::fabs(sv[k] - m.sv[i * m.dim + k]));
    }
    CHECK(coef_diff < 1e-9);
    CHECK(sv_diff < 1e-7);  // the same support vectors (model files keep 8 significant digits)
    // Decision values of our batched predictor against LIBSVM's svm_predict_values on the
    // same decision function held in memory at full precision.
    std::vector<std::vector<svm_node>> sv_nodes(m.nsv());
    std::vector<svm_node*> sv_ptr(m.nsv());
    for (std::size_t i = 0; i < m.nsv(); ++i) {
      for (uint32_t k = 0; k < m.dim; ++k)
        if (m.sv[i * m.dim + k] != 0) sv_nodes[i].push_back({static_cast<int>(k + 1), m.sv[i * m.dim + k]});
      sv_nodes[i].push_back({-1, 0});
      sv_ptr[i] = sv_nodes[i].data();
    }
    std::vector<double> coef = m.coef;
    double* coef_rows[1] = {coef.data()};
    double rho = m.rho;
    int labels[2] = {m.label0, -m.label0};
    int first_class = 0;
    while (first_class < static_cast<int>(m.nsv()) && m.coef[first_class] > 0) ++first_class;
    int nsv_per[2] = {first_class, static_cast<int>(m.nsv()) - first_class};
    svm_model mem{};
    mem.param.svm_type = C_SVC;
    mem.param.kernel_type = kernel == "linear" ? LINEAR : RBF;
    mem.param.gamma = m.kernel.gamma;
    mem.nr_class = 2;
    mem.l = static_cast<int>(m.nsv());
    mem.SV = sv_ptr.data();
    mem.sv_coef = coef_rows;
    mem.rho = &rho;
    mem.label = labels;
    mem.nSV = nsv_per;
    std::vector<double> X(test->rows() * m.dim), dec(test->rows());
    for (std::size_t r = 0; r < test->rows(); ++r) m.scaling.apply(test->row(r), X.data() + r * m.dim, m.dim);
    svm::decision_values(m, X.data(), test->rows(), dec.data());
    double dec_diff = 0;
    for (std::size_t r = 0; r < test->rows(); ++r) {
      std::vector<svm_node> nodes;
      for (uint32_t k = 0; k < m.dim; ++k)
        if (X[r * m.dim + k] != 0) nodes.push_back({static_cast<int>(k + 1), X[r * m.dim + k]});
      nodes.push_back({-1, 0});
      double d;
      svm_predict_values(&mem, nodes.data(), &d);
      dec_diff = std::max(dec_diff, std::fabs(d - dec[r]));
    }
    CHECK(dec_diff < 1e-9);
    // svm-predict -b 1 probabilities against the stage's per-candidate output.
    REQUIRE(sh("svm-predict -b 1 " + t / "test.txt" + " " + t / "cli.model" + " " + t / "cli.out") == 0);
    std::ifstream pin(t / "cli.out");
    std::string header;
    std::getline(pin, header);  // "labels 1 -1" or "labels -1 1"
    std::istringstream hs(header);
    std::string word;
    int first = 0;
    hs >> word >> first;
    auto probs = g.get<Probabilities>("predict", "probabilities");
    double p_diff = 0;
    for (std::size_t r = 0; r < test->rows(); ++r) {
      double label, pa, pb;
      pin >> label >> pa >> pb;
      double pos = first == 1 ? pa : pb;
      p_diff = std::max(p_diff, std::fabs(pos - probs->p[test->candidate[r]]));
    }
    CHECK(p_diff < 2e-6);  // svm-predict prints 6 digits; the output is float
    svm_free_and_destroy_model(&cli);
  }
}

TEST_CASE("fast prediction agrees with LIBSVM's svm_predict_probability loop", "[learning]") {
  TempDir t;
  auto fast = run_graph_with(full_registry(), t, learn_graph("<param name=\"gamma\" value=\"0.2\"/>"), "fast.xml");
  auto lib = run_graph_with(full_registry(), t, learn_graph("<param name=\"gamma\" value=\"0.2\"/>", "",
                                                            "<param name=\"method\" value=\"libsvm\"/>"), "lib.xml");
  REQUIRE(fast.res.ok);
  REQUIRE(lib.res.ok);
  auto a = fast.get<Probabilities>("predict", "probabilities"), b = lib.get<Probabilities>("predict", "probabilities");
  REQUIRE(a->p.size() == b->p.size());
  double worst = 0;
  for (std::size_t k = 0; k < a->p.size(); ++k) worst = std::max(worst, std::fabs(double(a->p[k]) - b->p[k]));
  CHECK(worst < 1e-4);
  // The AVX2 product (when this CPU has it) and the baseline one give the same decisions.
  {
    auto m = svm::ModelData::deserialize(fast.get<Model>("train", "model")->payload);
    auto test = fast.get<Samples>("test", "samples");
    std::vector<double> X(test->rows() * m.dim);
    for (std::size_t r = 0; r < test->rows(); ++r) m.scaling.apply(test->row(r), X.data() + r * m.dim, m.dim);
    std::vector<float> Xf(X.begin(), X.end());
    std::vector<double> exact(test->rows()), simd(test->rows()), base(test->rows());
    svm::decision_values(m, X.data(), test->rows(), exact.data());
    svm::FastPredictor with(m, true), without(m, false);
    CHECK_FALSE(without.uses_simd());
    with.decision_values(Xf.data(), test->rows(), simd.data());
    without.decision_values(Xf.data(), test->rows(), base.data());
    double d1 = 0, d2 = 0;
    for (std::size_t r = 0; r < test->rows(); ++r) {
      d1 = std::max(d1, std::fabs(simd[r] - exact[r]));
      d2 = std::max(d2, std::fabs(base[r] - exact[r]));
    }
    INFO("simd " << with.uses_simd() << ": max |dec - exact| " << d1 << " (baseline " << d2 << ")");
    CHECK(d1 < 1e-4);
    CHECK(d2 < 1e-4);
  }
  // The classes are separable enough that the model is far from random.
  double pos = 0, neg = 0, np = 0, nn = 0;
  for (std::size_t k = 0; k < a->p.size(); ++k) (a->label[k] > 0 ? (pos += a->p[k], np += 1) : (neg += a->p[k], nn += 1));
  CHECK(pos / np > neg / nn + 0.2);
}

TEST_CASE("chi-square and two-part kernels agree with a direct kernel computation", "[learning]") {
  for (std::string kernel : {"chi2", "two_part"}) {
    TempDir t;
    auto g = run_graph_with(full_registry(), t, learn_graph("<param name=\"kernel\" value=\"" + kernel +
                                                            "\"/><param name=\"gamma\" value=\"0.5\"/><param name=\"gamma_b\" value=\"0.5\"/>"));
    INFO(kernel << ": " << g.res.error);
    REQUIRE(g.res.ok);
    auto m = svm::ModelData::deserialize(g.get<Model>("train", "model")->payload);
    CHECK(m.scaling.mode == "per_block");
    auto test = g.get<Samples>("test", "samples");
    auto probs = g.get<Probabilities>("predict", "probabilities");
    // Our own formula: exp(-g sum (a-b)^2/(a+b)); two-part: 0.5 rbf(head, g_a = 1) + 0.5 chi2(histogram).
    auto direct = [&](const double* a, const double* b) {
      double chi = 0, head = 0;
      for (uint32_t k = 0; k < m.dim; ++k) {
        if (kernel == "two_part" && k < 2) {
          head += (a[k] - b[k]) * (a[k] - b[k]);
          continue;
        }
        if (a[k] + b[k] > 0) chi += (a[k] - b[k]) * (a[k] - b[k]) / (a[k] + b[k]);
      }
      return kernel == "chi2" ? std::exp(-0.5 * chi) : 0.5 * std::exp(-1.0 * head) + 0.5 * std::exp(-0.5 * chi);
    };
    double worst = 0;
    std::vector<double> x(m.dim);
    for (std::size_t r = 0; r < test->rows(); ++r) {
      m.scaling.apply(test->row(r), x.data(), m.dim);
      for (double v : x) REQUIRE(v >= 0);
      double dec = -m.rho;
      for (std::size_t i = 0; i < m.nsv(); ++i) dec += m.coef[i] * direct(x.data(), m.sv.data() + i * m.dim);
      worst = std::max(worst, std::fabs(svm::positive_probability(m, dec) - probs->p[test->candidate[r]]));
    }
    CHECK(worst < 1e-6);
  }
}

TEST_CASE("learning: bad inputs are clear errors", "[learning][bad-input]") {
  TempDir t;
  auto empty = run_graph_with(full_registry(), t, learn_graph("", "<param name=\"n\" value=\"0\"/>"), "empty.xml");
  INFO(empty.res.error);
  CHECK(empty.res.error.find("the training set is empty") != std::string::npos);
  auto single = run_graph_with(full_registry(), t, learn_graph("", "<param name=\"positive_share\" value=\"0\"/>"), "single.xml");
  CHECK(single.res.error.find("the training set holds a single class (0 positive of 500)") != std::string::npos);
  auto nan = run_graph_with(full_registry(), t, learn_graph("", "<param name=\"with_nan\" value=\"true\"/>"), "nan.xml");
  CHECK(nan.res.error.find("has a non-finite feature 0") != std::string::npos);
  CHECK(nan.res.error.find("node 'train' (stage svm.train)") != std::string::npos);
  // A model trained on one layout, applied to samples of another.
  auto other = run_graph_with(full_registry(), t, R"(<graph>
  <node id="data" stage="test.samples"/>
  <node id="test" stage="test.samples"><param name="other_layout" value="true"/></node>
  <node id="train" stage="svm.train"><input port="samples" from="data.samples"/></node>
  <node id="predict" stage="svm.predict"><input port="model" from="train.model"/>
    <input port="samples" from="test.samples"/><input port="candidates" from="test.candidates"/></node>
</graph>)", "layout.xml");
  CHECK(other.res.error.find("the model was trained on features [height(1), orientation(1), vfh_viewpoint(8) = 10] but the "
                             "samples have [height(1), orientation(1), shape(8) = 10]") != std::string::npos);
  // A truncated model payload.
  auto ok = run_graph_with(full_registry(), t, learn_graph(""), "ok.xml");
  REQUIRE(ok.res.ok);
  auto payload = ok.get<Model>("train", "model")->payload;
  CHECK_THROWS_WITH(svm::ModelData::deserialize(payload.substr(0, payload.size() / 2)), Catch::Contains("truncated"));
}

TEST_CASE("prior=corrected moves Platt's probabilities to the scans' prior recorded at balancing, same ranking", "[learning][fast]") {
  // 500 samples -> balance (k = 2, negatives kept at extraction with probability 0.25) ->
  // svm.train -> svm.predict with each prior.
  const std::string g = R"(<graph seed="5">
  <node id="data" stage="test.samples"><param name="n" value="500"/></node>
  <node id="test" stage="test.samples"><param name="n" value="300"/></node>
  <node id="balance" stage="samples.balance"><param name="extraction_negative_share" value="0.25"/>
    <input port="samples" from="data.samples"/></node>
  <node id="train" stage="svm.train"><param name="gamma" value="0.2"/><input port="samples" from="balance.samples"/></node>
  <node id="as_trained" stage="svm.predict"><input port="model" from="train.model"/>
    <input port="samples" from="test.samples"/><input port="candidates" from="test.candidates"/></node>
  <node id="corrected" stage="svm.predict"><param name="prior" value="corrected"/><input port="model" from="train.model"/>
    <input port="samples" from="test.samples"/><input port="candidates" from="test.candidates"/></node>
  <node id="unbalanced" stage="svm.train"><param name="gamma" value="0.2"/><input port="samples" from="data.samples"/></node>
</graph>)";
  TempDir t;
  auto r = run_graph_with(full_registry(), t, g, "prior.xml");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto data = r.get<Samples>("data", "samples");
  auto bal = r.get<Samples>("balance", "samples");
  double P = 0, N = 0, bp = 0;
  for (auto y : data->y) (y > 0 ? P : N) += 1;
  for (auto y : bal->y) bp += y > 0;
  const double prior_samples = P / (P + N / 0.25), prior_set = bp / static_cast<double>(bal->rows());
  auto model = r.get<Model>("train", "model");
  CHECK(std::stod(model->meta.at("pre.prior.samples")) == Approx(prior_samples).epsilon(1e-5));
  CHECK(std::stod(model->meta.at("pre.prior.training_set")) == Approx(prior_set).epsilon(1e-5));
  REQUIRE(prior_samples < prior_set);
  auto a = r.get<Probabilities>("as_trained", "probabilities"), b = r.get<Probabilities>("corrected", "probabilities");
  REQUIRE(a->p.size() == b->p.size());
  const double ra = std::stod(model->meta.at("pre.prior.samples")), rb = std::stod(model->meta.at("pre.prior.training_set"));
  const double odds = (ra / (1 - ra)) / (rb / (1 - rb));
  double worst = 0, sum_a = 0, sum_b = 0;
  std::size_t order_breaks = 0;
  for (std::size_t k = 0; k < a->p.size(); ++k) {
    double want = odds * a->p[k] / (odds * a->p[k] + 1 - a->p[k]);
    worst = std::max(worst, std::fabs(want - b->p[k]));
    sum_a += a->p[k];
    sum_b += b->p[k];
    for (std::size_t j = 0; j < k; ++j) order_breaks += (a->p[j] < a->p[k]) != (b->p[j] < b->p[k]) && a->p[j] != a->p[k];
  }
  CHECK(worst < 1e-6);  // float rounding of the stored probabilities
  CHECK(order_breaks == 0);
  CHECK(sum_b < sum_a);
  // A model trained on unbalanced samples records no priors: corrected is refused, naming why.
  {
    std::string g2 = g;
    g2.replace(g2.find("<input port=\"model\" from=\"train.model\"/>\n    <input port=\"samples\" from=\"test.samples\"/><input port=\"candidates\" from=\"test.candidates\"/></node>\n  <node id=\"unbalanced\""),
               std::string("<input port=\"model\" from=\"train.model\"/>").size(), "<input port=\"model\" from=\"unbalanced.model\"/>");
    auto bad = run_graph_with(full_registry(), t, g2, "prior_bad.xml");
    CHECK_FALSE(bad.res.ok);
    CHECK(bad.res.error.find("prior=corrected needs the class priors") != std::string::npos);
  }
}

TEST_CASE("samples.hard_negatives adds the negatives the first model scores highest, none twice, capped per scene", "[learning][fast]") {
  // 600 samples -> balance (k = 1) -> svm.train -> mine k = 1 per positive -> svm.train again.
  auto graph = [](const std::string& mine_params) {
    return R"(<graph seed="5">
  <node id="data" stage="test.samples"><param name="n" value="600"/><param name="separation" value="0.6"/></node>
  <node id="balance" stage="samples.balance"><param name="k" value="1"/><input port="samples" from="data.samples"/></node>
  <node id="first" stage="svm.train"><param name="gamma" value="0.2"/><input port="samples" from="balance.samples"/></node>
  <node id="mine" stage="samples.hard_negatives">)" + mine_params + R"(<input port="model" from="first.model"/>
    <input port="samples" from="data.samples"/><input port="training_set" from="balance.samples"/></node>
  <node id="second" stage="svm.train"><param name="gamma" value="0.2"/><input port="samples" from="mine.samples"/></node>
</graph>)";
  };
  TempDir t;
  auto r = run_graph_with(full_registry(), t, graph("<param name=\"max_scene_share\" value=\"0\"/>"), "mine.xml");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto data = r.get<Samples>("data", "samples");
  auto bal = r.get<Samples>("balance", "samples");
  auto mined = r.get<Samples>("mine", "samples");
  auto m = svm::ModelData::deserialize(r.get<Model>("first", "model")->payload);
  std::size_t positives = 0;
  for (auto y : bal->y) positives += y > 0;
  REQUIRE(mined->rows() == bal->rows() + positives);
  // The set comes first, unchanged.
  for (std::size_t i = 0; i < bal->rows() * bal->dim; ++i) REQUIRE(mined->x[i] == bal->x[i]);
  for (std::size_t i = 0; i < bal->rows(); ++i) {
    REQUIRE(mined->y[i] == bal->y[i]);
    REQUIRE(mined->qpoint[i] == bal->qpoint[i]);
    REQUIRE(mined->scene_ids.at(mined->scene[i]) == bal->scene_ids.at(bal->scene[i]));
  }
  // The first model's score of every negative of the data (exact decision values).
  std::vector<double> X(data->rows() * data->dim), dec(data->rows());
  for (std::size_t r2 = 0; r2 < data->rows(); ++r2) m.scaling.apply(data->row(r2), X.data() + r2 * data->dim, data->dim);
  svm::decision_values(m, X.data(), data->rows(), dec.data());
  const double sign = m.label0 == 1 ? 1 : -1;
  std::set<uint32_t> in_set(bal->qpoint.begin(), bal->qpoint.end()), added;
  double lowest_added = HUGE_VAL;
  for (std::size_t r2 = bal->rows(); r2 < mined->rows(); ++r2) {
    const uint32_t q = mined->qpoint[r2];
    CHECK(mined->y[r2] < 0);
    CHECK(in_set.count(q) == 0);
    CHECK(added.insert(q).second);
    for (uint32_t k = 0; k < data->dim; ++k) REQUIRE(mined->row(r2)[k] == data->row(q)[k]);
    lowest_added = std::min(lowest_added, sign * dec[q]);
  }
  // Every negative left out scores no higher than the lowest one taken (float predictor: 1e-4).
  double highest_left = -HUGE_VAL, random_mean = 0, added_mean = 0;
  std::size_t random_n = 0;
  for (std::size_t q = 0; q < data->rows(); ++q) {
    if (data->y[q] > 0) continue;
    if (in_set.count(static_cast<uint32_t>(q))) random_mean += sign * dec[q], ++random_n;
    else if (added.count(static_cast<uint32_t>(q))) added_mean += sign * dec[q];
    else highest_left = std::max(highest_left, sign * dec[q]);
  }
  CHECK(highest_left <= lowest_added + 1e-4);
  CHECK(added_mean / static_cast<double>(added.size()) > random_mean / static_cast<double>(random_n));
  // The direction against LIBSVM's own predictor (so a sign error shared with the decision
  // values above cannot pass): the mined negatives are the likelier positives.
  {
    svm_model* lib = svm::load_libsvm(m);
    int labels[2];
    svm_get_labels(lib, labels);
    auto p_lib = [&](std::size_t q) {
      std::vector<double> xs(data->dim);
      m.scaling.apply(data->row(q), xs.data(), data->dim);
      std::vector<svm_node> nodes;
      for (uint32_t k = 0; k < data->dim; ++k)
        if (xs[k] != 0) nodes.push_back({static_cast<int>(k + 1), xs[k]});
      nodes.push_back({-1, 0});
      double est[2];
      svm_predict_probability(lib, nodes.data(), est);
      return labels[0] == 1 ? est[0] : est[1];
    };
    double p_added = 0, p_random = 0;
    for (auto q : added) p_added += p_lib(q);
    for (std::size_t q = 0; q < data->rows(); ++q)
      if (data->y[q] < 0 && in_set.count(static_cast<uint32_t>(q))) p_random += p_lib(q);
    svm_free_and_destroy_model(&lib);
    CHECK(p_added / static_cast<double>(added.size()) > p_random / static_cast<double>(random_n));
  }
  CHECK(std::stod(mined->provenance.at("prior.training_set")) == Approx(static_cast<double>(positives) / static_cast<double>(mined->rows())));
  CHECK(mined->provenance.at("prior.hard_negatives") == std::to_string(positives));
  CHECK(r.get<Model>("second", "model") != nullptr);

  // One scene may give at most a quarter of the mined negatives (the default): with one
  // scene, a quarter is all there is, and the log says so.
  auto capped = run_graph_with(full_registry(), t, graph(""), "mine_capped.xml");
  INFO(capped.res.error << capped.log);
  REQUIRE(capped.res.ok);
  CHECK(capped.get<Samples>("mine", "samples")->rows() ==
        bal->rows() + static_cast<std::size_t>(std::ceil(0.25 * static_cast<double>(positives))));
  CHECK(capped.log.find("could be mined for the") != std::string::npos);

  // A model of another classifier is refused, naming what mining needs.
  std::string g = graph("");
  g.replace(g.find("stage=\"svm.train\"><param name=\"gamma\" value=\"0.2\"/><input port=\"samples\" from=\"balance.samples\"/>"),
            std::string("stage=\"svm.train\"><param name=\"gamma\" value=\"0.2\"/>").size(), "stage=\"gbt.train\">");
  auto bad = run_graph_with(full_registry(), t, g, "mine_gbt.xml");
  CHECK_FALSE(bad.res.ok);
  CHECK(bad.res.error.find("mining needs an svm.train model") != std::string::npos);
  // A training set drawn from other samples is refused: its rows would be mined again.
  std::string g2 = graph("");
  g2.replace(g2.find("<node id=\"balance\""), 0,
             "<node id=\"other\" stage=\"test.samples\"><param name=\"n\" value=\"700\"/></node>\n  ");
  g2.replace(g2.find("<input port=\"samples\" from=\"data.samples\"/></node>\n  <node id=\"first\""),
             std::string("<input port=\"samples\" from=\"data.samples\"/>").size(), "<input port=\"samples\" from=\"other.samples\"/>");
  auto other = run_graph_with(full_registry(), t, g2, "mine_other.xml");
  CHECK_FALSE(other.res.ok);
  CHECK(other.res.error.find("draw training_set from input 'samples'") != std::string::npos);
}
