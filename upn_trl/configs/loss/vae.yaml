# Negative ELBO: squared error summed over pixels + kl_weight * KL(q(z|o) || N(0, I)), per image.
_target_: upn_trl.objectives.VAELoss
kl_weight: 1.0
