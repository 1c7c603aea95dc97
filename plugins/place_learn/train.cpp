// place.train — multinomial logistic regression (logistic.hpp) from place.features rows of
// training rooms to their place; λ chosen by stratified k-fold cross-validation on those
// rooms only (highest accuracy, or with select=log_loss lowest log-loss), then the model
// refitted on all of them.
#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/kernel/util.hpp"
#include "logistic.hpp"
#include "stages.hpp"

namespace ctx3d::place_learn {

namespace lr = place_lr;

StageSpec Train::spec() {
  return StageSpec("place.train",
                   "Multinomial logistic regression (L2 penalty, Newton's method) from per-room features "
                   "(place.features) to the place category; lambda chosen by stratified k-fold cross-validation "
                   "on the training rooms (by accuracy or log-loss, ties to the larger lambda), then refitted on all of them.").uses_seed()
      .input(kFeatures, "training rooms: scene, place, numeric feature columns (place.features)")
      .output(kModel, "format ctx3d-place-lr/1: places, columns with their training mean and sd, weights")
      .param(Param::List(kColumns, "ctx.*").describe(
          "glob patterns ('*', '?') on column names choosing the features, e.g. ctx.*,geom.*; each must match"))
      .param(Param::List(kLambda, "0.001,0.01,0.1,1,10")
                 .range(1e-12, 1e12)
                 .describe("candidate L2 penalties on the mean log-loss over standardised columns"))
      .param(Param::Enum(kSelect, "accuracy", {"accuracy", "log_loss"})
                 .describe("what chooses lambda: the highest cross-validated accuracy or the lowest cross-validated "
                           "log-loss (mean -log p of the true place); ties to the larger lambda"))
      .param(Param::Int(kFolds, 5).range(2, 100000).describe("cross-validation folds (at most the number of rooms)"))
      .param(Param::Float(kClip, 0).range(0, 1e6).describe(
          "clamp standardised features to [-clip, clip] in fit and prediction (0: no clamp), so a column nearly "
          "constant on the training rooms cannot make a new room's prediction certain"))
      .param(Param::String(kPrefix, "").describe("prefix of the written file (place_cv.csv)"));
}

void Train::run(Context& ctx) {
  auto t = ctx.in(kFeatures);
  int c_scene = column_index(*t, "scene"), c_place = column_index(*t, "place");
  if (c_scene < 0 || c_place < 0) throw Error("input 'features' needs the columns scene and place (place.features makes them)");
  std::vector<std::string> available;
  for (std::size_t k = 0; k < t->columns.size(); ++k)
    if (static_cast<int>(k) != c_scene && static_cast<int>(k) != c_place) available.push_back(t->columns[k]);

  // Columns: table order, each once, every pattern matching something.
  auto patterns = ctx.get(kColumns);
  if (patterns.empty()) throw Error("columns is empty: give glob patterns such as ctx.* or geom.*");
  std::vector<bool> chosen(t->columns.size(), false);
  for (auto& pat : patterns) {
    bool any = false;
    for (std::size_t k = 0; k < t->columns.size(); ++k) {
      if (static_cast<int>(k) == c_scene || static_cast<int>(k) == c_place) continue;
      if (lr::glob_match(pat, t->columns[k])) chosen[k] = any = true;
    }
    if (!any)
      throw Error("columns: the pattern '" + pat + "' matches no column (available: " +
                  (available.empty() ? std::string("none") : join(available, ", ")) + ")");
  }
  std::vector<std::size_t> cols;
  std::vector<std::string> names;
  for (std::size_t k = 0; k < t->columns.size(); ++k)
    if (chosen[k]) cols.push_back(k), names.push_back(t->columns[k]);

  // Rows of rooms with a place.
  std::map<std::string, std::size_t> per_place;
  std::vector<std::size_t> rows;
  std::size_t unknown = 0;
  std::set<std::string> seen;
  for (std::size_t r = 0; r < t->rows.size(); ++r) {
    if (t->rows[r].size() != t->columns.size())
      throw Error("input 'features': row " + std::to_string(r + 1) + " has " + std::to_string(t->rows[r].size()) +
                  " cells for " + std::to_string(t->columns.size()) + " columns");
    const auto& room = t->rows[r][static_cast<std::size_t>(c_scene)];
    if (!seen.insert(room).second) throw Error("input 'features': room '" + room + "' appears twice");
    const auto& place = t->rows[r][static_cast<std::size_t>(c_place)];
    if (place.empty()) {
      ++unknown;
      continue;
    }
    rows.push_back(r);
    ++per_place[place];
  }
  if (unknown) ctx.warn(std::to_string(unknown) + " room(s) without a place are left out of training");
  if (per_place.empty())
    throw Error("place.train needs rooms of at least 2 places, and no training room has a place (place.features takes "
                "it from its scenes input: connect the rooms there)");
  if (per_place.size() < 2)
    throw Error("place.train needs rooms of at least 2 places, the training rooms have " + std::to_string(per_place.size()) +
                " ('" + per_place.begin()->first + "')");
  std::vector<std::string> places, few;
  for (auto& [p, n] : per_place) {
    places.push_back(p);
    if (n < 2) few.push_back(p + " (" + std::to_string(n) + ")");
  }
  if (!few.empty()) throw Error("place.train needs at least 2 training rooms per place; too few: " + join(few, ", "));
  std::map<std::string, int> index;
  for (std::size_t k = 0; k < places.size(); ++k) index[places[k]] = static_cast<int>(k);

  lr::Matrix X;
  std::vector<int> y;
  for (auto r : rows) {
    std::vector<double> x;
    for (auto c : cols) x.push_back(cell_number(*t, r, c, "input 'features'"));
    X.push_back(std::move(x));
    y.push_back(index[t->rows[r][static_cast<std::size_t>(c_place)]]);
  }

  auto lambdas = ctx.get(kLambda);
  if (lambdas.empty()) throw Error("lambda is empty: give at least one candidate penalty");
  {
    std::set<double> u(lambdas.begin(), lambdas.end());
    if (u.size() != lambdas.size()) throw Error("lambda lists a value twice");
  }
  const std::size_t P = places.size() * (1 + names.size());
  if (P > 6000)
    throw Error(std::to_string(names.size()) + " columns x " + std::to_string(places.size()) +
                " places are too many parameters for Newton's method here (at most 6000): choose fewer columns");
  int folds = ctx.get(kFolds);
  if (folds > static_cast<int>(X.size())) {
    ctx.warn("folds = " + std::to_string(folds) + " is more than the " + std::to_string(X.size()) +
             " training rooms: leave-one-out");
  }
  const auto select = ctx.get(kSelect);
  lr::CvResult cv;
  lr::Model m;
  try {
    lr::Options opt;
    opt.clip = ctx.get(kClip);
    cv = lr::cross_validate(X, names, y, places, lambdas, folds, ctx.seed(), opt);
    cv.best = lr::select_lambda(cv, select == "log_loss" ? lr::Select::log_loss : lr::Select::accuracy);
    m = lr::fit(X, names, y, places, lambdas[cv.best], opt);
  } catch (const lr::LrError& e) {
    throw Error(e.what());
  }
  if (!m.converged)
    ctx.warn("the fit did not converge in " + std::to_string(m.iterations) + " iterations (max |gradient| " +
             Param::format_number(m.gradient_max) + ")");
  if (!m.dropped.empty()) ctx.warn("constant on the training rooms, left out: " + join(m.dropped, ", "));
  if (m.columns.empty()) ctx.warn("every chosen column is constant: the model predicts the training shares only");
  std::size_t correct = 0;
  for (std::size_t i = 0; i < X.size(); ++i) correct += lr::argmax(lr::predict_row(m, X[i])) == y[i];

  std::ostringstream cvcsv;
  cvcsv << "lambda,cv_accuracy,cv_log_loss,chosen\n";
  std::string cvtext;
  for (std::size_t k = 0; k < lambdas.size(); ++k) {
    cvcsv << Param::format_number(lambdas[k]) << "," << Param::format_number(cv.accuracy[k]) << ","
          << Param::format_number(cv.log_loss[k]) << "," << (k == cv.best ? 1 : 0) << "\n";
    cvtext += (k ? "," : "") + Param::format_number(lambdas[k]) + ":" + Param::format_number(cv.accuracy[k]);
    ctx.metric("cv_accuracy@" + Param::format_number(lambdas[k]), cv.accuracy[k]);
  }
  std::ofstream(ctx.output_file(ctx.get(kPrefix) + "place_cv.csv")) << cvcsv.str();

  auto model = std::make_shared<Model>();
  model->format = lr::kFormat;
  model->payload = lr::to_payload(m);
  model->meta["columns"] = join(m.columns, ",");
  model->meta["dropped_columns"] = join(m.dropped, ",");
  model->meta["places"] = join(places, ",");
  model->meta["lambda"] = Param::format_number(m.lambda);
  model->meta["clip"] = Param::format_number(m.clip);
  model->meta["cv_accuracy"] = Param::format_number(cv.accuracy[cv.best]);
  model->meta["cv_log_loss"] = Param::format_number(cv.log_loss[cv.best]);
  model->meta["select"] = select;
  model->meta["cv"] = cvtext;
  model->meta["folds"] = std::to_string(cv.folds);
  model->meta["rooms"] = std::to_string(X.size());
  model->meta["seed"] = std::to_string(ctx.seed());

  ctx.metric("cv_accuracy", cv.accuracy[cv.best]);
  ctx.metric("cv_log_loss", cv.log_loss[cv.best]);
  ctx.metric("lambda", m.lambda);
  ctx.metric("clip", m.clip);
  if (lambdas.size() > 1 && m.lambda == *std::min_element(lambdas.begin(), lambdas.end()))
    ctx.warn("the chosen lambda " + Param::format_number(m.lambda) +
             " is the smallest candidate: the best penalty may lie below the list (add smaller values to lambda)");
  ctx.metric("rooms", static_cast<double>(X.size()));
  ctx.metric("places", static_cast<double>(places.size()));
  ctx.metric("columns", static_cast<double>(m.columns.size()));
  ctx.metric("columns_dropped", static_cast<double>(m.dropped.size()));
  ctx.metric("folds", cv.folds);
  ctx.metric("train_accuracy", static_cast<double>(correct) / static_cast<double>(X.size()));
  ctx.metric("iterations", m.iterations);
  ctx.info("columns", join(m.columns, ", "));
  {  // what the other criterion would have chosen (on the same training rooms only)
    auto other = lr::select_lambda(cv, select == "log_loss" ? lr::Select::accuracy : lr::Select::log_loss);
    ctx.metric(std::string("lambda_by_") + (select == "log_loss" ? "accuracy" : "log_loss"), lambdas[other]);
  }
  ctx.info("cv", "cross-validated accuracy per lambda: " + cvtext + "; chosen by " + select + ": " +
                     Param::format_number(m.lambda));
  ctx.log("place model: " + std::to_string(places.size()) + " places, " + std::to_string(m.columns.size()) +
          " columns, lambda " + Param::format_number(m.lambda) + ", cv accuracy " +
          Param::format_number(cv.accuracy[cv.best]) + " over " + std::to_string(X.size()) + " rooms in " +
          std::to_string(cv.folds) + " folds");
  ctx.out(kModel, model);
}

}  // namespace ctx3d::place_learn
