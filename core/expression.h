// Expression-valued case parameters: a function of x, y, z, t given as text, e.g.
// "4*0.3*y*(0.41-y)/0.41^2" or "0.07*pi/0.776*sin(2*pi*t/0.776)".
//
// Backed by muParser; the text is compiled once when the case is loaded (so syntax errors
// and unknown variables are input errors, reported with file:line) and evaluated many
// times. Constants: pi, e. A plain number is an expression too (and evaluates fastest).
// Evaluation is not thread-safe on one object: copy it per thread.
#pragma once

#include <memory>
#include <string>

#include "core/input_error.h"

namespace sortflow {

class Expression {
 public:
  Expression();  ///< the constant 0
  explicit Expression(double constant);
  /// Compile `text`; throws InputError naming `key` and `where` on a bad expression.
  Expression(const std::string& text, const std::string& key, const SourcePos& where);
  Expression(const Expression& other);
  Expression& operator=(const Expression& other);
  Expression(Expression&&) noexcept;
  Expression& operator=(Expression&&) noexcept;
  ~Expression();

  double operator()(double x, double y, double z, double t) const;
  bool is_constant() const { return !parser_; }
  bool depends_on_space() const { return uses_space_; }
  const std::string& text() const { return text_; }

 private:
  void compile(const std::string& key, const SourcePos& where);
  std::string text_;
  double constant_ = 0.0;
  bool uses_space_ = false;
  struct Parser;
  std::unique_ptr<Parser> parser_;
};

}  // namespace sortflow
