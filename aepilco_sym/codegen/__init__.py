"""Code generation: the objective with its gradient (``generate_objective``, loaded in process
by ``CompiledObjective``) and a learned policy u = pi(x) (``policy_source``) as self-contained
C that needs only libc and libm. Compiling goes through native/build.py."""

from .compiled import CompiledObjective, compiled_value_grad, infer_literal_sign
from .objective_c import (
    CODEGEN_BACKENDS,
    DEFAULT_FLAGS,
    GeneratedObjective,
    generate_objective,
    value_grad_function,
)
from .policy_c import (
    POLICY_FLAGS,
    CPolicy,
    check_policy,
    compile_policy,
    policy_rounding_scale,
    policy_source,
    write_policy,
)

__all__ = ["CODEGEN_BACKENDS", "DEFAULT_FLAGS", "POLICY_FLAGS", "CPolicy", "CompiledObjective",
           "GeneratedObjective", "check_policy", "compile_policy", "compiled_value_grad",
           "generate_objective", "infer_literal_sign", "policy_rounding_scale", "policy_source",
           "value_grad_function", "write_policy"]
