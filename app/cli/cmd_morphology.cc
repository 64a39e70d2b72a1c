// wingbeat morphology: build morphology.json from a planform CSV or a microscope wing image,
// and print R, S, c̄, r₂ of an existing one.

#include <cstdio>
#include <filesystem>

#include "app/cli/commands.h"
#include "app/cli/validators.h"
#include "core/error.h"
#include "core/morphology.h"
#include "core/output_files.h"

namespace wingbeat::cli {
namespace {

void PrintMorphology(const Morphology& m) {
  const Planform& w = m.wing;
  std::printf("wing length R      %.4f mm\n", w.WingLength());
  std::printf("wing area S        %.4f mm^2\n", w.Area());
  std::printf("mean chord c       %.4f mm\n", w.MeanChord());
  std::printf("r2                 %.4f mm (%.3f R)\n", w.RadiusOfGyration(),
              w.RadiusOfGyration() / w.WingLength());
  std::printf("hinge distance l_r %.4f mm\n", m.body.HingeDistance());
  std::printf("body length        %.4f mm, %zu ellipsoids\n", m.body.BodyLength(),
              m.body.ellipsoids.size());
  if (m.hindwing_boundary)
    std::printf("hindwing boundary  (%.4f, %.4f) - (%.4f, %.4f) mm (xi, eta)\n",
                m.hindwing_boundary->a.x(), m.hindwing_boundary->a.y(),
                m.hindwing_boundary->b.x(), m.hindwing_boundary->b.y());
}

// The --hindwing-boundary values (ξ1, η1, ξ2, η2) on m's planform, validated.
void SetHindwingBoundary(const std::vector<double>& v, Morphology* m) {
  if (v.size() != 4) throw Error("morphology: --hindwing-boundary takes xi1,eta1,xi2,eta2 (mm)");
  HindwingBoundary h;
  h.a = {v[0], v[1]};
  h.b = {v[2], v[3]};
  h.Check(m->wing, "morphology --hindwing-boundary");
  m->hindwing_boundary = h;
}

struct MorphologyOptions {
  std::string input, output, csv, image, templ;
  double mm_per_px = 0;
  std::vector<double> base, tip, hindwing;
  int trailing_side = 0;
  double hair_opening = 0;
  bool force = false;
};

// Prints an existing morphology.json; with --hindwing-boundary writes a copy with it.
void PrintOrCopy(const MorphologyOptions& o) {
  if (o.input.empty()) throw Error("morphology: give a morphology.json, or a planform source");
  Morphology m = Morphology::Load(o.input);
  if (!o.hindwing.empty()) {
    if (o.output.empty())
      throw Error("morphology: --hindwing-boundary needs --output (a copy with the boundary)");
    CheckOutputFile(o.output, o.force);
    SetHindwingBoundary(o.hindwing, &m);
    m.Save(o.output);
  }
  PrintMorphology(m);
}

// A new morphology.json from a planform source and the template's body.
void Create(const MorphologyOptions& o) {
  if (o.output.empty()) throw Error("morphology: --output is required when creating one");
  CheckOutputFile(o.output, o.force);
  Morphology m = o.templ.empty() ? Morphology() : Morphology::Load(o.templ);
  // A template's membrane belongs to its own planform, not the new one.
  if (m.HasMembrane())
    std::printf("the template's wing.membrane_xi_eta_mm is not kept (it belongs to its "
                "planform)\n");
  m.membrane = Planform();
  if (m.hindwing_boundary && o.hindwing.empty())
    std::printf("the template's wing.hindwing_boundary_xi_eta_mm is not kept (it belongs to "
                "its planform)\n");
  m.hindwing_boundary.reset();
  if (!o.csv.empty()) {
    if (o.hair_opening > 0) throw Error("morphology: --hair-opening needs --wing-image");
    m.wing = Planform::FromCsv(o.csv);
  } else {
    PlanformImageOptions opt;
    opt.mm_per_pixel = o.mm_per_px;
    if (o.base.size() != 2 || o.tip.size() != 2)
      throw Error("morphology: --wing-image needs --base u v and --tip u v");
    opt.base_px = {o.base[0], o.base[1]};
    opt.tip_px = {o.tip[0], o.tip[1]};
    opt.trailing_side = o.trailing_side;
    opt.hair_opening_px = o.hair_opening;
    WingImageOutlines outlines = WingOutlinesFromImage(o.image, opt);
    m.wing = std::move(outlines.planform);
    m.membrane = std::move(outlines.membrane);
  }
  if (!o.hindwing.empty()) SetHindwingBoundary(o.hindwing, &m);
  const std::filesystem::path out(o.output);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  m.Save(out);
  PrintMorphology(m);
  if (m.HasMembrane())
    std::printf("membrane area      %.4f mm^2 (%.0f%% of the wing; the rest is the brim of "
                "hairs)\n",
                m.membrane.Area(), 100 * m.membrane.Area() / m.wing.Area());
}

}  // namespace

void AddMorphologyCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "morphology",
      "Create or inspect morphology.json (wing planform + body). With --planform-csv or\n"
      "--wing-image a new file is written from --template (body, hinges) and the new planform.\n"
      "--hindwing-boundary adds the fore/hindwing boundary (the line the hindwing folds about)\n"
      "to the new file, or with a morphology.json and --output to a copy of it.");
  auto o = std::make_shared<MorphologyOptions>();
  cmd->add_option("morphology", o->input, "morphology.json to print (when not creating one)");
  cmd->add_option("--planform-csv", o->csv, "planform CSV: xi_mm,eta_mm per vertex");
  cmd->add_option("--wing-image", o->image, "microscope image of the cut-off wing");
  cmd->add_option("--mm-per-px", o->mm_per_px, "image scale for --wing-image")
      ->check(FinitePositive("the image scale"));
  cmd->add_option("--base", o->base, "wing base in the image: u v (px)")->expected(2);
  cmd->add_option("--tip", o->tip, "a point on the pitch axis near the tip: u v (px)")
      ->expected(2);
  cmd->add_option("--trailing-side", o->trailing_side,
                  "trailing edge right (+1) or left (-1) of base->tip; 0 = auto")
      ->check(IntIn(-1, 1, "the trailing side"));
  cmd->add_option("--hair-opening", o->hair_opening,
                  "with --wing-image: also extract the membrane inside the brim of marginal "
                  "hairs (wing.membrane_xi_eta_mm, which `fit --membrane-steps` uses), as what a "
                  "morphological opening by a disk this wide (px) keeps: wider than a hair, "
                  "narrower than the stalk; 0 = none")
      ->check(FiniteIn(0, 10000, "the hair opening"));
  cmd->add_option("--hindwing-boundary", o->hindwing,
                  "the fore/hindwing boundary, about which the hindwing folds by gamma: two "
                  "points xi1,eta1,xi2,eta2 (mm) on the hindwing's leading edge "
                  "(wing.hindwing_boundary_xi_eta_mm)")
      ->delimiter(',')
      ->expected(4);
  cmd->add_option("--template", o->templ, "existing morphology.json to take the body from");
  cmd->add_option("-o,--output", o->output, "where to write the new morphology.json");
  cmd->add_flag("--force", o->force, "overwrite an existing output file");
  cmd->callback([o] {
    if (o->csv.empty() && o->image.empty())
      PrintOrCopy(*o);
    else
      Create(*o);
  });
}

}  // namespace wingbeat::cli
