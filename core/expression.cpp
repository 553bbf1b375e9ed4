#include "core/expression.h"

#include <muParser.h>

#include <cmath>
#include <cstdlib>

namespace sortflow {

struct Expression::Parser {
  mu::Parser p;
  double x = 0, y = 0, z = 0, t = 0;
  Parser() {
    p.DefineVar("x", &x);
    p.DefineVar("y", &y);
    p.DefineVar("z", &z);
    p.DefineVar("t", &t);
    p.DefineConst("pi", M_PI);
  }
};

Expression::Expression() = default;
Expression::Expression(double constant) : text_(std::to_string(constant)), constant_(constant) {}

Expression::Expression(const std::string& text, const std::string& key, const SourcePos& where)
    : text_(text) {
  compile(key, where);
}

void Expression::compile(const std::string& key, const SourcePos& where) {
  // A plain number needs no parser.
  char* end = nullptr;
  double v = std::strtod(text_.c_str(), &end);
  if (end != text_.c_str() && *end == '\0') {
    constant_ = v;
    return;
  }
  auto parser = std::make_unique<Parser>();
  try {
    parser->p.SetExpr(text_);
    const auto& used = parser->p.GetUsedVar();  // parses, throws on syntax errors
    uses_space_ = used.count("x") || used.count("y") || used.count("z");
    double probe = parser->p.Eval();
    (void)probe;
  } catch (mu::Parser::exception_type& e) {
    throw InputError(key + " is not a valid expression of x, y, z, t: \"" + text_ + "\": " +
                     e.GetMsg() + " (" + where.str() + ")");
  }
  parser_ = std::move(parser);
}

Expression::Expression(const Expression& o)
    : text_(o.text_), constant_(o.constant_), uses_space_(o.uses_space_) {
  if (o.parser_) {
    parser_ = std::make_unique<Parser>();
    parser_->p.SetExpr(text_);
  }
}
Expression& Expression::operator=(const Expression& o) {
  if (this != &o) {
    Expression tmp(o);
    *this = std::move(tmp);
  }
  return *this;
}
Expression::Expression(Expression&&) noexcept = default;
Expression& Expression::operator=(Expression&&) noexcept = default;
Expression::~Expression() = default;

double Expression::operator()(double x, double y, double z, double t) const {
  if (!parser_) return constant_;
  parser_->x = x;
  parser_->y = y;
  parser_->z = z;
  parser_->t = t;
  return parser_->p.Eval();
}

}  // namespace sortflow
